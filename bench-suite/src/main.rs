//! The `bench-suite` program: see [`bench_suite::cli`].

use std::process::ExitCode;

fn main() -> ExitCode {
    bench_suite::cli::main()
}
