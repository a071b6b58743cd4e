//! The `gnomon` command line.

mod cli;

fn main() {
    // Before anything else: a build for a CPU model's extensions (RUSTFLAGS="-C target-cpu=...")
    // on an older CPU would otherwise die of an illegal instruction in the argument parser.
    // Only C runs to check and to say so. (The default build is for the x86-64 baseline and
    // has nothing to check.)
    gnomon::cpu::exit_if_unsupported();
    // A GNOMON_CPU the kernels cannot follow is refused before any work.
    if let Err(e) = gnomon::cpu::Path::check() {
        eprintln!("gnomon: {e}");
        std::process::exit(2);
    }
    std::process::exit(cli::run());
}
