//! The `vkshade` command line (CLI.md).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::main()
}
