//! The built-in contact laws by keyword, so study files and commands can name them.

use feedtwin_contact_sdk::{ContactLaw, MaterialTable};
use std::sync::Arc;

/// Keywords of the built-in laws.
pub const BUILTIN: &[&str] = &[
    "hertz_mindlin",
    "hertz_mindlin+rolling",
    "hm_jkr",
    "hm_jkr+rolling",
    "linear_spring",
    "linear_spring+rolling",
];

/// Builds the built-in law `name` over `materials`.
pub fn builtin(name: &str, materials: &MaterialTable) -> Result<Arc<dyn ContactLaw>, String> {
    Ok(match name {
        "hertz_mindlin" => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(materials)),
        "hertz_mindlin+rolling" => {
            Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(materials))
        }
        "hm_jkr" => Arc::new(feedtwin_hm_jkr::hm_jkr(materials)),
        "hm_jkr+rolling" => Arc::new(feedtwin_hm_jkr::hm_jkr_rolling(materials)),
        "linear_spring" => {
            Arc::new(feedtwin_linear_spring::linear_spring(materials).map_err(|e| e.to_string())?)
        }
        "linear_spring+rolling" => Arc::new(
            feedtwin_linear_spring::linear_spring_rolling(materials).map_err(|e| e.to_string())?,
        ),
        other => {
            return Err(format!(
                "unknown contact law `{other}`; known: {}",
                BUILTIN.join(", ")
            ));
        }
    })
}
