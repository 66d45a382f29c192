fn main() -> std::process::ExitCode {
    glint_experiments::cli::main_entry()
}
