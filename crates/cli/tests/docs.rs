//! The command line's reference holds together: every flag that any
//! `vkshade … --help` prints is in docs/cli.md, and every command has its
//! section there.

mod common;

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

use common::anchors;

fn root() -> PathBuf {
    common::repo()
}

/// The help text of `vkshade` followed by `words` and `--help`.
fn help(words: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_vkshade"))
        .args(words)
        .arg("--help")
        .output()
        .unwrap();
    assert!(o.status.success(), "{words:?} --help: {o:?}");
    String::from_utf8(o.stdout).unwrap()
}

/// The subcommands a help text lists under `Commands:`.
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

/// The long flags a help text names.
fn flags(help: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for word in help.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-')) {
        if let Some(name) = word.strip_prefix("--") {
            if name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                out.insert(format!("--{}", name.trim_end_matches('-')));
            }
        }
    }
    out
}

#[test]
fn every_flag_of_every_help_is_in_the_command_line_reference() {
    let doc = std::fs::read_to_string(root().join("docs/cli.md")).unwrap();
    let mut commands: Vec<Vec<String>> = vec![vec![]];
    let mut missing = Vec::new();
    let mut seen = 0;
    while let Some(words) = commands.pop() {
        let refs: Vec<&str> = words.iter().map(String::as_str).collect();
        let text = help(&refs);
        for sub in subcommands(&text) {
            let mut next = words.clone();
            next.push(sub);
            commands.push(next);
        }
        for flag in flags(&text) {
            seen += 1;
            if !doc.contains(&format!("`{flag}`")) {
                missing.push(format!("vkshade {} {flag}", words.join(" ")));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "flags that docs/cli.md does not name (as `--flag`):\n{}",
        missing.join("\n")
    );
    assert!(seen > 60, "only {seen} flags seen");
}

#[test]
fn every_command_has_its_section_in_the_command_line_reference() {
    let doc = std::fs::read_to_string(root().join("docs/cli.md")).unwrap();
    let heads = anchors(&doc);
    for command in subcommands(&help(&[])) {
        let anchor = format!("vkshade-{command}");
        assert!(heads.contains(&anchor), "no section for vkshade {command}");
    }
}
