//! The `decohere` binary: every failure is one line on stderr and exit status 2.

use clap::error::ErrorKind;
use clap::Parser;

fn main() {
    let cli = match decohere::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => e.exit(),
        Err(e) => {
            // clap's first line names the bad value and what is allowed; the rest is usage boilerplate.
            let text = e.to_string();
            eprintln!("{}", text.lines().next().unwrap_or("error: invalid arguments"));
            std::process::exit(2);
        }
    };
    if let Err(e) = decohere::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
