fn main() -> std::process::ExitCode {
    flexbeam::cli::main()
}
