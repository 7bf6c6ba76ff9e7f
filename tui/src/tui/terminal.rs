//! Terminal set-up and restoration: raw mode and the alternate screen on entry, both undone by
//! a guard's `Drop` (an early `?` return) and by a panic hook (a panic on the UI thread), so
//! the user's shell is never left in raw mode.

use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::cursor::Show;
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::{
    EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use std::io::{self, Stdout, stdout};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};
use std::thread::{self, ThreadId};

/// The terminal the UI draws on.
pub type Term = Terminal<CrosstermBackend<Stdout>>;

/// True between [`Guard::enter`] and its drop.
static ACTIVE: AtomicBool = AtomicBool::new(false);
/// The thread that owns the terminal.
static UI_THREAD: Mutex<Option<ThreadId>> = Mutex::new(None);
static HOOK: Once = Once::new();

/// Owns the terminal while the UI runs; restores it when dropped.
pub struct Guard {
    /// The terminal to draw on.
    pub term: Term,
}

impl Guard {
    /// Enters raw mode and the alternate screen, installing the panic hook first.
    pub fn enter() -> io::Result<Self> {
        install_panic_hook();
        *UI_THREAD.lock().unwrap_or_else(|e| e.into_inner()) = Some(thread::current().id());
        enable_raw_mode()?;
        ACTIVE.store(true, Ordering::SeqCst);
        // NOTE: from here on a failure must restore what was already changed.
        let term = execute!(stdout(), EnterAlternateScreen)
            .and_then(|()| Terminal::new(CrosstermBackend::new(stdout())));
        match term {
            Ok(mut term) => {
                term.hide_cursor()?;
                term.clear()?;
                Ok(Self { term })
            }
            Err(e) => {
                restore();
                Err(e)
            }
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        restore();
    }
}

/// Leaves the alternate screen and raw mode, shows the cursor; does nothing when the UI is not
/// active (so the guard and the panic hook can both call it).
pub fn restore() {
    if ACTIVE.swap(false, Ordering::SeqCst) {
        let _ = disable_raw_mode();
        let _ = execute!(stdout(), LeaveAlternateScreen, Show);
    }
}

fn install_panic_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let on_ui = *UI_THREAD.lock().unwrap_or_else(|e| e.into_inner())
                == Some(thread::current().id());
            if on_ui {
                restore();
                previous(info);
            } else if !ACTIVE.load(Ordering::SeqCst) {
                previous(info);
            }
            // NOTE: a panic on the runner's threads while the UI is up is not printed over
            // the screen; the runner thread's join error carries it into the UI's log.
        }));
    });
}
