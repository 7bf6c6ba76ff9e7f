//! The built-in Hertz–Mindlin + JKR law (`feedtwin_hm_jkr::hm_jkr`, no rolling part) as a
//! `cdylib` plugin, from the same code: its parameters (surface energy included) come from the
//! material table, so it declares none. Compose it with a host rolling part as
//! `plugin:PATH+rolling` or `+cdt`.

use feedtwin_hm_jkr::HmJkr;

feedtwin_contact_sdk::export_composed_plugin!(
    HmJkr,
    c"hm_jkr",
    c"0.1.0",
    c"Hertz-Mindlin with JKR adhesion; parameters from the material table",
    |m| Ok(feedtwin_hm_jkr::hm_jkr(m))
);
