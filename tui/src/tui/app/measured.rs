//! The measured data set a study is compared with (`--measured DIR`): its history and this
//! session's comparison.

use super::App;
use feedtwin_studies::compare::Comparison;
use feedtwin_studies::history::Entry;

/// The measured data set the study is compared with (`--measured DIR`).
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Its directory.
    pub dir: String,
    /// Every compare against it so far, oldest first (its `history.json`).
    pub history: Vec<Entry>,
    /// This session's comparison, once the study has finished.
    pub latest: Option<Comparison>,
    /// What the comparison is doing, in words.
    pub status: String,
}

impl Measured {
    /// A measured set with its history so far, to be compared when the study finishes.
    pub fn new(dir: String, history: Vec<Entry>) -> Self {
        Self {
            dir,
            history,
            latest: None,
            status: "compared with this study when every scenario has finished".into(),
        }
    }
}

impl App {
    /// The finished study was compared with the measured set: the comparison and the updated
    /// history go to the measured view, the outcome in words to its status and the log.
    pub(super) fn compared(&mut self, r: Result<(Comparison, Vec<Entry>), String>) {
        let line = match &r {
            Ok((c, h)) => format!(
                "compared with the measurements: overall error {:.4} (iteration {})",
                c.overall_error,
                h.len()
            ),
            Err(e) => format!("compare failed: {e}"),
        };
        if let Some(m) = &mut self.measured {
            m.status = line.clone();
            if let Ok((c, h)) = r {
                m.latest = Some(c);
                m.history = h;
            }
        }
        self.push_log(line);
    }
}
