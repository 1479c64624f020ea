//! SIGINT and SIGTERM for long runs: the first signal is noted, not obeyed at once, so the record being
//! written completes; the run then says how to resume and exits with 128 + the signal (130 for Ctrl-C, 143
//! for SIGTERM). A second signal of the same kind kills at once (the default action), for a run that is stuck.
//!
//! Only commands that can stop cleanly [`install`] the handlers (`eval`, through
//! [`run_pool`](crate::benchmark::run_pool)); every other command keeps the default behaviour.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use crate::error::EvalError;

struct Flags {
    /// The signal received (0: none).
    signal: Arc<AtomicUsize>,
}

static FLAGS: OnceLock<Flags> = OnceLock::new();
static HINT: Mutex<String> = Mutex::new(String::new());

/// SIGINT's number.
pub const SIGINT: i32 = signal_hook::consts::SIGINT;
/// SIGTERM's number.
pub const SIGTERM: i32 = signal_hook::consts::SIGTERM;

/// Installs the handlers (idempotent).
///
/// # Errors
/// [`EvalError::Config`] when the OS refuses a handler.
pub fn install() -> Result<(), EvalError> {
    if FLAGS.get().is_some() {
        return Ok(());
    }
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM] {
        let seen = Arc::new(AtomicBool::new(false));
        let err = |e: std::io::Error| EvalError::Config {
            field: "signal handlers".into(),
            reason: format!("cannot install a handler for {}: {e}", signal_name(sig)),
        };
        // Order matters: the conditional default is checked before `seen` is set, so only a second signal
        // kills.
        signal_hook::flag::register_conditional_default(sig, Arc::clone(&seen)).map_err(err)?;
        signal_hook::flag::register(sig, seen).map_err(err)?;
        signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize).map_err(err)?;
    }
    let _ = FLAGS.set(Flags { signal });
    Ok(())
}

/// The signal received since [`install`], if any.
pub fn pending() -> Option<i32> {
    FLAGS
        .get()
        .map(|f| f.signal.load(Ordering::SeqCst))
        .filter(|&s| s != 0)
        .and_then(|s| i32::try_from(s).ok())
}

/// What [`stop_now`] says to do next (e.g. "rerun the same command to resume").
pub fn set_hint(hint: impl Into<String>) {
    if let Ok(mut h) = HINT.lock() {
        *h = hint.into();
    }
}

/// Ends the process for `signal`: says so and how to resume (the [`set_hint`] text) on stderr, then exits
/// with [`exit_code`]. Called only where every record handed over so far is on disk; work still running on
/// other threads (an episode in progress) is abandoned and reruns on resume.
pub fn stop_now(signal: i32) -> ! {
    let hint = HINT.lock().map(|h| h.clone()).unwrap_or_default();
    eprintln!("\nerror: {}", EvalError::Interrupted { signal, hint });
    // Workers still inside an episode keep running while `exit` runs the C++ runtime's exit handlers, which
    // tear down libtorch's operator registry: a BcPolicy worker's next tensor op then fails, and its panic
    // ("Could not run 'aten::zeros' with arguments from the 'CPU' backend") followed this message. Their
    // episodes are abandoned anyway (they rerun on resume), so from here on a panic has nothing to say.
    std::panic::set_hook(Box::new(|_| {}));
    // `_exit`, not `exit`: the C and C++ exit handlers (libtorch's registries, Mesa's and MuJoCo's
    // globals) would be torn down under those same workers, and in about one signal in six a worker's
    // next render or tensor op then died of SIGSEGV, so the run ended by a signal instead of 130 / 143
    // (regression test `regression_a_signal_during_episodes_never_ends_in_a_crash`). Every record is
    // already synced (`ResultsFile::append`), so the handlers had nothing left to save.
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    signal_hook::low_level::exit(i32::from(exit_code(signal)))
}

/// `SIGINT`, `SIGTERM`, or `signal N`.
pub fn signal_name(signal: i32) -> String {
    match signal {
        SIGINT => "SIGINT".into(),
        SIGTERM => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

/// The exit status for a run stopped by `signal`: 128 + its number.
pub fn exit_code(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_are_the_shells() {
        assert_eq!((exit_code(SIGINT), exit_code(SIGTERM)), (130, 143));
        assert_eq!(signal_name(SIGTERM), "SIGTERM");
    }
}
