//! The built-in linear spring-dashpot law (`feedtwin_linear_spring::linear_spring`, no rolling
//! part) as a `cdylib` plugin, from the same code: its stiffness and restitution come from the
//! material table (a zero `normal_stiffness` is refused as invalid parameters). Compose it with
//! a host rolling part as `plugin:PATH+rolling` or `+cdt`.

use feedtwin_linear_spring::LinearSpring;

feedtwin_contact_sdk::export_composed_plugin!(
    LinearSpring,
    c"linear_spring",
    c"0.1.0",
    c"Linear spring-dashpot with restitution damping; parameters from the material table",
    |m| feedtwin_linear_spring::linear_spring(m).map_err(|e| e.to_string())
);
