//! The built-in Hertz–Mindlin law (`feedtwin_hertz_mindlin::hertz_mindlin`, no rolling part) as
//! a `cdylib` plugin, from the same code: its parameters come from the material table, so it
//! declares none. Compose it with a host rolling part as `plugin:PATH+rolling` or `+cdt`.

use feedtwin_hertz_mindlin::HertzMindlin;

feedtwin_contact_sdk::export_composed_plugin!(
    HertzMindlin,
    c"hertz_mindlin",
    c"0.1.0",
    c"Hertz-Mindlin (no slip), EDEM form; parameters from the material table",
    |m| Ok(feedtwin_hertz_mindlin::hertz_mindlin(m))
);
