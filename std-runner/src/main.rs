//! The `decohere` binary.

use clap::Parser;

fn main() {
    let cli = decohere::cli::Cli::parse();
    if let Err(e) = decohere::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
