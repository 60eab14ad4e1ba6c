//! The `decohere` binary: every failure is one line on stderr and exit status 2.

use clap::error::ErrorKind;
use clap::Parser;

fn main() {
    let cli = match decohere::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => e.exit(),
        Err(e) => {
            // clap's first paragraph names the bad value and what is allowed; the rest (after a blank line) is
            // usage boilerplate. The value is quoted raw, so its own line breaks are escaped.
            let text = e.to_string();
            let head = text.split("\n\n").next().unwrap_or("").trim_end();
            let head = if head.is_empty() { "error: invalid arguments" } else { head };
            eprintln!("{}", decohere::error::single_line(head));
            std::process::exit(2);
        }
    };
    if let Err(e) = decohere::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
