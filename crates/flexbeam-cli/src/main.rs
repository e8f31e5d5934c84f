fn main() -> std::process::ExitCode {
    flexbeam_cli::cli::main()
}
