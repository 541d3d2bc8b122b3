//! `driving-study`: the driving studies on the simulator (`driving-study --help`).

fn main() -> std::process::ExitCode {
    ualfd_studies::cli::main()
}
