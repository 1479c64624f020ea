//! The `probeact` command: see `probeact --help`. Exit status: see [`probeact_eval::cli::exit_code`].

fn main() -> std::process::ExitCode {
    match probeact_eval::cli::main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(probeact_eval::cli::exit_code(&e))
        }
    }
}
