//! `studies tui`: the study runner with a live terminal UI. The runner works on a background
//! thread and sends its events over a channel; a second thread reads keys; both arrive on one
//! channel as [`app::Msg`], which the UI thread applies to its [`app::App`] and redraws (at
//! most ~30 frames a second, and only after a change). The UI never waits on a simulation.
//!
//! With `--executor slurm` the runner thread submits the study as a Slurm job array and turns
//! what it follows (the tasks' ends, the scenarios' progress
//! and samples files) into the same events ([`feedtwin_studies::slurm::run_study_on_slurm`]);
//! cancelling a scenario ends its task (`scancel`, checkpoint kept), pausing one is refused
//! with a line saying so, and tasks left running when the UI quits keep running (the same
//! command reattaches).

pub mod app;
pub mod terminal;
pub mod views;

use anyhow::{Context, Result, anyhow};
use app::{Action, App, Msg};
use feedtwin_studies::events::{Controls, Event};
use feedtwin_studies::runner::{RunOptions, run_study};
use feedtwin_studies::slurm::SlurmOptions;
use feedtwin_studies::study::{DEFAULT_STUDY, Study, default_study};
use ratatui::crossterm::event::{self, Event as TermEvent};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::thread;
use std::time::{Duration, Instant};

/// Shortest time between two frames (~30 fps).
const FRAME: Duration = Duration::from_millis(33);
/// How often the input thread checks whether it should stop.
const INPUT_POLL: Duration = Duration::from_millis(50);

/// What `studies tui` was asked for.
#[derive(Debug, Clone)]
pub struct Options {
    /// Study file; the embedded quick study when `None`.
    pub file: Option<PathBuf>,
    /// Output directory; the study's default (`results/<name>`) when `None`.
    pub out: Option<PathBuf>,
    /// Worker threads in total (0 = all cores).
    pub jobs: usize,
    /// Fidelity preset replacing the study's.
    pub fidelity: Option<String>,
    /// Measured set to compare the finished study with.
    pub measured: Option<PathBuf>,
    /// Run the scenarios as a Slurm job array with these options instead of on this machine
    /// (then `jobs` is each task's threads).
    pub slurm: Option<SlurmOptions>,
}

/// Runs the study in `opts` under the terminal UI until the user quits.
pub fn run(opts: Options) -> Result<()> {
    // NOTE: everything that can fail on the user's input fails here, before the terminal
    // switches to the alternate screen, so the message stays readable.
    let (study, text): (Study, String) = match &opts.file {
        Some(p) => crate::study_file::load_with_text(p)?,
        None => (default_study(), DEFAULT_STUDY.to_string()),
    };
    if let Some(f) = &opts.fidelity {
        study.clone().with_fidelity(f).map_err(|e| anyhow!("{e}"))?;
    }
    let out_dir = opts.out.clone().unwrap_or_else(|| study.default_out());
    let n = study.scenarios(1).len();
    let controls = Arc::new(Controls::new(n));
    let mut app = App::new(study.requirements);
    if opts.slurm.is_some() {
        app = app.on_slurm();
    }
    if let Some(m) = &opts.measured {
        feedtwin_studies::measurements::load_dir(m)?;
        let h = feedtwin_studies::history::read(&feedtwin_studies::history::path(m));
        app = app.with_measured(app::Measured::new(m.display().to_string(), h));
    }

    let (tx, rx) = mpsc::channel::<Msg>();
    let run_opts = RunOptions {
        out_dir: out_dir.clone(),
        jobs: opts.jobs,
        fidelity: opts.fidelity.clone(),
    };
    spawn_runner(
        study,
        run_opts,
        opts.measured.clone(),
        opts.slurm.clone().map(|o| (o, text)),
        controls.clone(),
        tx.clone(),
    )?;

    let mut guard = terminal::Guard::enter().context("cannot set up the terminal")?;
    let stop_input = Arc::new(AtomicBool::new(false));
    let input = spawn_input(tx, stop_input.clone())?;
    let result = event_loop(
        &mut guard.term,
        &mut app,
        &rx,
        &controls,
        opts.slurm.is_some(),
    );
    stop_input.store(true, Ordering::SeqCst);
    drop(guard);
    let _ = input.join();
    result?;

    match &app.runner_done {
        Some(Ok(true)) => println!("study finished; results in {}", out_dir.display()),
        Some(Ok(false)) => println!(
            "study incomplete; results so far in {} (run again to resume)",
            out_dir.display()
        ),
        Some(Err(e)) => return Err(anyhow!("the runner stopped: {e}")),
        None if opts.slurm.is_some() => println!(
            "left before the study ended; its Slurm tasks keep running (`squeue --me`) and write \
             into {}; the same command reattaches to them",
            out_dir.display()
        ),
        None => println!(
            "left before the runner stopped; checkpoints so far are in {} (run again to resume)",
            out_dir.display()
        ),
    }
    Ok(())
}

/// Starts `run_study` (or, given `slurm`'s options and the study's text, the Slurm executor)
/// on its own thread, with a forwarder that turns its events into [`Msg::Sim`] and, after the
/// last one, compares a finished study with `measured` (sending [`Msg::Compared`]) and sends
/// [`Msg::RunnerDone`].
fn spawn_runner(
    study: Study,
    opts: RunOptions,
    measured: Option<PathBuf>,
    slurm: Option<(SlurmOptions, String)>,
    controls: Arc<Controls>,
    tx: Sender<Msg>,
) -> Result<()> {
    let (ev_tx, ev_rx) = mpsc::channel::<Event>();
    let opts_out = opts.out_dir.clone();
    let runner = thread::Builder::new()
        .name("study-runner".into())
        .spawn(move || {
            match &slurm {
                Some((o, text)) => feedtwin_studies::slurm::run_study_on_slurm(
                    &study, text, &opts, o, ev_tx, &controls,
                ),
                None => run_study(&study, &opts, ev_tx, controls),
            }
            .map_err(|e| format!("{e:#}"))
        })?;
    thread::Builder::new()
        .name("study-events".into())
        .spawn(move || {
            // NOTE: the event channel closes when run_study returns (it owns every sender), so
            // RunnerDone always comes after the runner's last event.
            for e in ev_rx {
                if tx.send(Msg::Sim(e)).is_err() {
                    return;
                }
            }
            let done = runner.join().unwrap_or_else(|p| {
                Err(p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .map_or("the runner panicked".into(), |m| {
                        format!("the runner panicked: {m}")
                    }))
            });
            if let (Some(m), Ok(true)) = (&measured, &done) {
                let r = feedtwin_studies::compare::compare_and_record(
                    m,
                    &opts_out,
                    &opts_out.join("compare"),
                    &Default::default(),
                )
                .map(|(c, h, _)| (c, h))
                .map_err(|e| format!("{e:#}"));
                let _ = tx.send(Msg::Compared(r));
            }
            let _ = tx.send(Msg::RunnerDone(done));
        })?;
    Ok(())
}

/// Reads keys and resizes until `stop` is set.
fn spawn_input(tx: Sender<Msg>, stop: Arc<AtomicBool>) -> Result<thread::JoinHandle<()>> {
    Ok(thread::Builder::new()
        .name("tui-input".into())
        .spawn(move || {
            while !stop.load(Ordering::SeqCst) {
                // NOTE: poll with a timeout rather than block in read(), so the thread sees
                // `stop` and never eats a key meant for the shell after the UI has gone.
                match event::poll(INPUT_POLL) {
                    Ok(false) => continue,
                    Ok(true) => {}
                    Err(_) => return,
                }
                let msg = match event::read() {
                    Ok(TermEvent::Key(k)) => Msg::Key(k),
                    Ok(TermEvent::Resize(w, h)) => Msg::Resize(w, h),
                    Ok(_) => continue,
                    Err(_) => return,
                };
                if tx.send(msg).is_err() {
                    return;
                }
            }
        })?)
}

/// Applies messages and redraws until an [`Action::Exit`]; with `on_slurm` quitting leaves at
/// once (the tasks keep running, the same command reattaches).
fn event_loop(
    term: &mut terminal::Term,
    app: &mut App,
    rx: &mpsc::Receiver<Msg>,
    controls: &Controls,
    on_slurm: bool,
) -> Result<()> {
    let size = term.size()?;
    app.update(Msg::Resize(size.width, size.height));
    term.draw(|f| f.render_widget(&*app, f.area()))?;
    let mut last_draw = Instant::now();
    let mut dirty = false;
    loop {
        let wait = if dirty {
            FRAME.saturating_sub(last_draw.elapsed())
        } else {
            Duration::from_millis(500)
        };
        let first = match rx.recv_timeout(wait) {
            Ok(m) => Some(m),
            Err(RecvTimeoutError::Timeout) => None,
            // NOTE: both producers gone (cannot happen while the input thread runs); leave.
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        };
        // NOTE: apply everything already queued before drawing, so a burst of samples costs
        // one frame; stop draining when a frame is due so a flood cannot starve the screen.
        let mut next = first;
        while let Some(msg) = next {
            dirty = true;
            match app.update(msg) {
                Some(Action::CancelAll) if on_slurm => return Ok(()),
                Some(Action::Control { index, cmd }) => controls.set(index, cmd),
                Some(Action::CancelAll) => controls.cancel_all(),
                Some(Action::Exit) => return Ok(()),
                None => {}
            }
            if last_draw.elapsed() >= FRAME {
                break;
            }
            next = rx.try_recv().ok();
        }
        if dirty && last_draw.elapsed() >= FRAME {
            term.draw(|f| f.render_widget(&*app, f.area()))?;
            last_draw = Instant::now();
            dirty = false;
        }
    }
}

#[cfg(test)]
mod bench;
