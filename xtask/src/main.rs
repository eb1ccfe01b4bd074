//! The project's commands: `cargo xtask <command>`.
//!
//! For now the only command is `tidy`, which checks the workspace layout
//! (the same check runs as a unit test in `cargo test --workspace`).
#![allow(clippy::print_stdout)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod tidy;

/// The project's commands.
#[derive(Parser)]
#[command(name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check crate dependencies against the table in docs/architecture.md.
    Tidy,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Tidy => {
            let problems = tidy::check(&tidy::workspace_root());
            if problems.is_empty() {
                println!("tidy: ok");
                ExitCode::SUCCESS
            } else {
                for p in &problems {
                    eprintln!("{p}");
                }
                eprintln!("tidy: {} problem(s)", problems.len());
                ExitCode::FAILURE
            }
        }
    }
}
