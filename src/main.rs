//! The `vkshade` command line (docs/cli.md); it lives in the library,
//! behind the `cli` feature, so that it can use what the library keeps
//! private.

fn main() -> std::process::ExitCode {
    vkshade::cli_main()
}
