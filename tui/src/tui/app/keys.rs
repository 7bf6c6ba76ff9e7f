//! What each key does in each view: switching views, moving the selection, sorting, choosing
//! the material, pausing, cancelling and quitting.

use super::{Action, App, Column, State, View};
use feedtwin_studies::events::Command;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// Why `p` does nothing on a Slurm scenario, and what does instead.
pub const SLURM_NO_PAUSE: &str = "cannot pause a Slurm scenario from the TUI; c cancels it \
     (scancel of its task; its checkpoint is kept and the same command resumes it)";

impl App {
    pub(super) fn key(&mut self, k: KeyEvent) -> Option<Action> {
        // NOTE: Windows terminals also report releases; act on presses (and repeats) only.
        if k.kind == KeyEventKind::Release {
            return None;
        }
        let ctrl_c = k.modifiers.contains(KeyModifiers::CONTROL)
            && matches!(k.code, KeyCode::Char('c') | KeyCode::Char('C'));
        if ctrl_c || k.code == KeyCode::Char('q') {
            return self.quit();
        }
        match k.code {
            KeyCode::Tab => self.view = View::ALL[(self.view.position() + 1) % View::ALL.len()],
            KeyCode::BackTab => {
                self.view =
                    View::ALL[(self.view.position() + View::ALL.len() - 1) % View::ALL.len()]
            }
            KeyCode::Char(c @ '1'..='5') => {
                self.view = View::ALL[usize::from(c as u8 - b'1')];
            }
            KeyCode::Enter => self.view = View::Detail,
            KeyCode::Esc => self.view = View::Overview,
            KeyCode::Up | KeyCode::Char('k') => self.step_selection(-1),
            KeyCode::Down | KeyCode::Char('j') => self.step_selection(1),
            KeyCode::Home | KeyCode::Char('g') => self.step_selection(isize::MIN),
            KeyCode::End | KeyCode::Char('G') => self.step_selection(isize::MAX),
            KeyCode::Left | KeyCode::Char('h') => self.step_horizontal(-1),
            KeyCode::Right | KeyCode::Char('l') => self.step_horizontal(1),
            KeyCode::Char('s') if self.view == View::Results => {
                self.sort.ascending = !self.sort.ascending
            }
            KeyCode::Char('m') => self.step_material(1),
            KeyCode::Char('p') | KeyCode::Char(' ') => return self.toggle_pause(),
            KeyCode::Char('c') => return self.cancel_selected(),
            _ => {}
        }
        None
    }

    fn quit(&mut self) -> Option<Action> {
        if !self.runner_busy() || self.quitting {
            // NOTE: a second q while cancelling leaves at once; checkpoints already written
            // stay, the scenario in flight loses at most its last interval.
            return Some(Action::Exit);
        }
        self.quitting = true;
        self.push_log("quitting: cancelling running scenarios (checkpoints are kept)".into());
        Some(Action::CancelAll)
    }

    fn toggle_pause(&mut self) -> Option<Action> {
        let s = self.scenarios.get_mut(self.selected)?;
        if self.on_slurm && !s.state.is_final() {
            // NOTE: a Slurm task holds its node while it runs; suspending it from here would
            // keep the allocation idle, and nothing would resume it after the UI quits.
            self.push_log(SLURM_NO_PAUSE.into());
            return None;
        }
        let cmd = match s.state {
            State::Running => {
                s.state = State::Paused;
                Command::Pause
            }
            State::Paused => {
                s.state = State::Running;
                Command::Run
            }
            _ => return None,
        };
        Some(Action::Control {
            index: self.selected,
            cmd,
        })
    }

    fn cancel_selected(&mut self) -> Option<Action> {
        let s = self.scenarios.get_mut(self.selected)?;
        if s.state.is_final() || s.cancel_requested {
            return None;
        }
        s.cancel_requested = true;
        Some(Action::Control {
            index: self.selected,
            cmd: Command::Cancel,
        })
    }

    /// Moves the selection by `d` rows (saturating); in the results view it walks the table's
    /// sorted rows, elsewhere the scenarios in study order.
    fn step_selection(&mut self, d: isize) {
        if self.scenarios.is_empty() {
            return;
        }
        let order: Vec<usize> = if self.view == View::Results {
            self.result_rows()
        } else {
            (0..self.scenarios.len()).collect()
        };
        if order.is_empty() {
            return;
        }
        let at = order.iter().position(|&i| i == self.selected);
        let next = match at {
            // NOTE: the selected scenario is not in the table yet: start at its top.
            None => 0,
            Some(p) => p.saturating_add_signed(d).min(order.len() - 1),
        };
        self.selected = order[next];
    }

    fn step_horizontal(&mut self, d: isize) {
        match self.view {
            View::Results => {
                let n = Column::ALL.len();
                let p = (self.sort.column.position() as isize + d).rem_euclid(n as isize);
                self.sort.column = Column::ALL[p as usize];
            }
            View::HeatMap => self.step_material(d),
            _ => {}
        }
    }

    fn step_material(&mut self, d: isize) {
        let n = self.materials().len();
        if n > 0 {
            self.material = (self.material as isize + d).rem_euclid(n as isize) as usize;
        }
    }
}
