//! The `gnomon` command line.

mod cli;

fn main() {
    // Before anything else: a build for x86-64-v3 on an older CPU would otherwise die of an
    // illegal instruction in the argument parser. Only C runs to check and to say so.
    gnomon::cpu::exit_if_unsupported();
    std::process::exit(cli::run());
}
