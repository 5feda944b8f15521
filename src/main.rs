//! The `hexnav` command line.

mod commands;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = commands::Cli::parse();
    commands::init_logging(cli.verbose, cli.quiet);
    match commands::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("hexnav: error: {}", commands::one_line(&err));
            std::process::ExitCode::from(commands::exit::exit_of(&err) as u8)
        }
    }
}
