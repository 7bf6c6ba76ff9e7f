//! The built-in contact laws by keyword, so study files and commands can name them.

use feedtwin_contact_sdk::{ContactLaw, MaterialTable};
use std::sync::Arc;

/// Keywords of the built-in laws. `+rolling` is the elastic–plastic spring-dashpot rolling
/// resistance (EPSD, holds statics), `+cdt` the constant directional torque (as LIGGGHTS `cdt`);
/// both have the rolling limit μr Fn Ri of the seed's Eq. 16.
pub const BUILTIN: &[&str] = &[
    "hertz_mindlin",
    "hertz_mindlin+rolling",
    "hertz_mindlin+cdt",
    "hm_jkr",
    "hm_jkr+rolling",
    "hm_jkr+cdt",
    "linear_spring",
    "linear_spring+rolling",
    "linear_spring+cdt",
];

/// Builds the built-in law `name` over `materials`.
pub fn builtin(name: &str, materials: &MaterialTable) -> Result<Arc<dyn ContactLaw>, String> {
    Ok(match name {
        "hertz_mindlin" => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin(materials)),
        "hertz_mindlin+rolling" => {
            Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_rolling(materials))
        }
        "hertz_mindlin+cdt" => Arc::new(feedtwin_hertz_mindlin::hertz_mindlin_cdt(materials)),
        "hm_jkr" => Arc::new(feedtwin_hm_jkr::hm_jkr(materials)),
        "hm_jkr+rolling" => Arc::new(feedtwin_hm_jkr::hm_jkr_rolling(materials)),
        "hm_jkr+cdt" => Arc::new(feedtwin_hm_jkr::hm_jkr_cdt(materials)),
        "linear_spring" => {
            Arc::new(feedtwin_linear_spring::linear_spring(materials).map_err(|e| e.to_string())?)
        }
        "linear_spring+rolling" => Arc::new(
            feedtwin_linear_spring::linear_spring_rolling(materials).map_err(|e| e.to_string())?,
        ),
        "linear_spring+cdt" => Arc::new(
            feedtwin_linear_spring::linear_spring_cdt(materials).map_err(|e| e.to_string())?,
        ),
        other => {
            return Err(format!(
                "unknown contact law `{other}`; known: {}",
                BUILTIN.join(", ")
            ));
        }
    })
}
