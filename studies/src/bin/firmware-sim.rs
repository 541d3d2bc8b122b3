//! `firmware-sim`: the old name of `driving-study`, kept for one release
//! (docs/design.md, "Names").

fn main() -> std::process::ExitCode {
    ualfd_studies::cli::main()
}
