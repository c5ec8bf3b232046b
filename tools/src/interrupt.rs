//! Interrupting long work without losing it: a render or a frame sequence that gets SIGINT
//! (Ctrl-C) or SIGTERM (a render farm ending or preempting a job) stops after the work in
//! hand and writes what it has: a progressive render (`--time-limit`, adaptive sampling)
//! after the pass in hand, a render of a fixed sample count after the pixels in hand (the
//! others at 0 samples, for `--skip-rendered` to finish: [`crate::resume`]), a render of
//! either kind stopped while its volumes load writes nothing, a sequence without starting
//! another frame. A second signal ends the process at once, as the first
//! would have without this (every file is written by rename, so earlier outputs stay
//! whole).
//!
//! Only the work that can stop cleanly [`arm`]s it (`plume render`, and `plume convert` of
//! a sequence).

use std::sync::atomic::{AtomicBool, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use signal_hook::consts::{SIGINT, SIGTERM};

/// The signal that asked to stop (0: none), and whether one has.
struct State {
    signal: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    /// What the note says is being finished; whether any of it has begun ([`begin`]), or
    /// an interrupt came first (one of [`IDLE`], [`BEGUN`], [`BEFORE`]); whether the note
    /// has been said.
    what: &'static str,
    phase: AtomicU8,
    noted: AtomicBool,
}

/// No work begun and no interrupt seen.
const IDLE: u8 = 0;
/// Work has begun: an interrupt finishes what is in hand.
const BEGUN: u8 = 1;
/// An interrupt came before any work began: none will.
const BEFORE: u8 = 2;

impl State {
    /// The phase once an interrupt is seen: work that had not begun never will.
    fn stopped_phase(&self) -> u8 {
        match self
            .phase
            .compare_exchange(IDLE, BEFORE, Ordering::SeqCst, Ordering::SeqCst)
        {
            Ok(_) => BEFORE,
            Err(p) => p,
        }
    }

    /// The note on stderr, once.
    fn note(&self) {
        if !self.noted.swap(true, Ordering::SeqCst) {
            if self.stopped_phase() == BEGUN {
                eprintln!(
                    "plume: interrupted: finishing {} and writing what it has (interrupt again \
                     to stop at once)",
                    self.what
                );
            } else {
                eprintln!("plume: interrupted before any work began: stopping");
            }
        }
    }
}

static STATE: OnceLock<Option<State>> = OnceLock::new();

/// Catches SIGINT and SIGTERM from now on, for the process's life (idempotent). A note on
/// stderr says, when the first arrives, that the work is finishing `what` (e.g. "the pass
/// in hand"). When the handlers cannot be installed the signals keep their default action.
pub fn arm(what: &'static str) {
    STATE.get_or_init(|| {
        let signal = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let mut ids = Vec::new();
        for sig in [SIGINT, SIGTERM] {
            // The default action first: it runs only once `stop` is set, by a first signal.
            let installed = signal_hook::flag::register_conditional_default(sig, stop.clone())
                .map(|id| ids.push(id))
                .and_then(|_| signal_hook::flag::register(sig, stop.clone()))
                .map(|id| ids.push(id))
                .and_then(|_| signal_hook::flag::register_usize(sig, signal.clone(), sig as usize))
                .map(|id| ids.push(id));
            if installed.is_err() {
                // All or nothing: a signal caught but never acted on would be ignored.
                for id in ids {
                    signal_hook::low_level::unregister(id);
                }
                return None;
            }
        }
        // Told from a thread of its own (a handler may not print), or by the work when it
        // stops first ([`acknowledge`]).
        std::thread::spawn(|| loop {
            std::thread::sleep(std::time::Duration::from_millis(50));
            if let Some(Some(s)) = STATE.get() {
                if s.stop.load(Ordering::SeqCst) {
                    s.note();
                    return;
                }
            }
        });
        Some(State {
            signal,
            stop,
            what,
            phase: AtomicU8::new(IDLE),
            noted: AtomicBool::new(false),
        })
    });
}

/// Asks to begin a piece of the work [`arm`] named (a render's passes or pixels, a frame):
/// whether to. It is no once an interrupt has been requested. The first yes marks the work
/// begun, so that an interrupt's note says what is in hand is being finished. An interrupt
/// seen before that (by this call or by the note) means no work begins at all, and the
/// note says so. One atomic decides between the two, so the note and the work never
/// disagree. Always yes when nothing is armed.
pub fn begin() -> bool {
    let Some(Some(s)) = STATE.get() else {
        return true;
    };
    if s.stop.load(Ordering::SeqCst) {
        s.stopped_phase();
        return false;
    }
    match s
        .phase
        .compare_exchange(IDLE, BEGUN, Ordering::SeqCst, Ordering::SeqCst)
    {
        Ok(_) | Err(BEGUN) => true,
        Err(_) => false,
    }
}

/// Says on stderr that an interrupt is being acted on, unless that has been said: for the
/// work to call where it stops, so that the note comes before the summary.
pub fn acknowledge() {
    if let Some(Some(s)) = STATE.get().filter(|_| requested()) {
        s.note();
    }
}

/// Whether an interrupt asked the work to stop.
pub fn requested() -> bool {
    matches!(STATE.get(), Some(Some(s)) if s.stop.load(Ordering::SeqCst))
}

/// The interrupting signal's name and the exit status a shell gives a process it ended
/// (128 + its number), once one has arrived.
pub fn signal() -> Option<(&'static str, u8)> {
    let Some(Some(s)) = STATE.get() else {
        return None;
    };
    if !s.stop.load(Ordering::SeqCst) {
        return None;
    }
    // (The handler sets the flag before the number: a reader between the two sees SIGINT.)
    Some(match s.signal.load(Ordering::SeqCst) as i32 {
        SIGTERM => ("SIGTERM", 128 + SIGTERM as u8),
        _ => ("SIGINT", 128 + SIGINT as u8),
    })
}
