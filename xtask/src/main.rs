//! `cargo xtask`: the commands that regenerate what the repository commits
//! besides source — the golden vectors and recorded drives in
//! `tests/golden/`, the fuzz seed corpora, the fixed-point accuracy
//! report, the C API's header and the plan of the house. Each writes deterministically from the sources and the shipped
//! blobs, so a regenerated file that differs is a behaviour change to
//! explain in its commit (`tests/golden/README.md`).

mod c_header;
mod dependencies;
mod fixed_accuracy;
mod fuzz_corpus;
mod golden;
mod house;
mod imports;
mod replay;
mod repo;
mod stack_bound;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Regenerates the repository's committed test vectors and reports.
#[derive(Parser)]
#[command(name = "xtask", bin_name = "cargo xtask", version)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// The golden blobs and vectors (f32 and fixed point) in tests/golden/: a seeded
    /// random paper-sized network and the exact outputs this build of mdn-core computes.
    Golden {
        /// Directory to write into instead of tests/golden/.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The recorded drives qemu-cortex-m replays (tests/golden/replay*.txt and the quantised
    /// driving blobs): rerun after a shipped driving blob or the controller changes.
    Replay,
    /// The fuzz targets' seed corpora in fuzz/corpus/ (regression-* files are kept).
    FuzzCorpus,
    /// Measures the fixed-point path against f32 and writes docs/fixed-point/accuracy.md
    /// (trains the study's absence-of-data MDN: a few minutes).
    FixedAccuracy {
        /// File to write instead of docs/fixed-point/accuracy.md.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The C API's header capi/include/ualfd.h, by cbindgen from capi/src (a test fails
    /// while the committed one is stale): rerun after changing an exported item.
    CHeader,
    /// The plan of the house: every crate by floor with who builds on whom, from the
    /// manifests; writes docs/house.png and prints the README's table (a test checks it).
    House,
    /// A static worst-case stack bound from a linked Cortex-M ELF: the deepest path through
    /// its call graph, frames from the compiler's .stack_sizes (when the ELF has one) and from
    /// the code; refuses indirect calls and recursion. Prints a markdown table; fails when a
    /// bound exceeds --budget or is below a painted measurement (docs/stack-bound.md).
    StackBound(stack_bound::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().task {
        Task::Golden { out } => golden::run(out),
        Task::Replay => replay::run(),
        Task::FuzzCorpus => fuzz_corpus::run(),
        Task::FixedAccuracy { out } => fixed_accuracy::run(out),
        Task::CHeader => c_header::run(),
        Task::House => house::run().map_err(Into::into),
        Task::StackBound(args) => stack_bound::run(&args).map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
