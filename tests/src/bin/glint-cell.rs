//! A copy of the `glint` binary built inside the test crate, so that whole-cell tests
//! can start nodes as separate processes (`CARGO_BIN_EXE_glint-cell`).
fn main() -> std::process::ExitCode {
    glint_experiments::cli::main_entry()
}
