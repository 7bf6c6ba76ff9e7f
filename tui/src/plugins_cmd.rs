//! `studies plugins`: lists the built-in contact laws and loaded plugins with their
//! parameters, checks a plugin through a two-sphere collision, and times a plugin law against
//! the compiled-in one on the sheared-box benchmark (alternating runs in one process).

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use feedtwin_studies::{bench, plugins};

/// The `plugins` subcommands.
#[derive(Subcommand)]
pub enum PluginsCmd {
    /// List the built-in laws and the plugins given with --plugin, with their parameters.
    ///
    /// Example: `studies plugins list --plugin target/release/libfeedtwin_plugin_capillary.so`
    List {
        /// A plugin library to describe (repeatable).
        #[arg(long = "plugin")]
        plugins: Vec<String>,
    },
    /// Load a plugin, validate its metadata and defaults, and run a two-sphere head-on
    /// collision through it (exit code 1 when a sanity check fails).
    ///
    /// Example: `studies plugins check target/release/libfeedtwin_plugin_hertz_mindlin.so`
    Check {
        /// The plugin library.
        path: String,
        /// Parameters as TOML text, e.g. `surface_tension = 0.02` (defaults when empty).
        #[arg(long, default_value = "")]
        params: String,
    },
    /// Time the sheared box with the compiled-in law of a variant and with a law spec,
    /// alternating, and print the median of each.
    ///
    /// Example: `studies plugins bench --law plugin:target/release/libfeedtwin_plugin_hertz_mindlin.so --variant c --steps 300`
    Bench {
        /// The law spec to compare, e.g. `plugin:PATH` (variant c) or `plugin:PATH+cdt` (a).
        #[arg(long)]
        law: String,
        /// Contact-model variant of the compiled-in law: a, b or c.
        #[arg(long, default_value = "c", value_parser = ["a", "b", "c"])]
        variant: String,
        /// Worker threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Timed steps per run.
        #[arg(long, default_value_t = 300)]
        steps: u64,
        /// Settling steps of the cached bed (as `studies bench`).
        #[arg(long, default_value_t = 20000)]
        settle_steps: u64,
        /// Runs of each law.
        #[arg(long, default_value_t = 5)]
        rounds: usize,
    },
}

/// Runs a `plugins` subcommand.
pub fn run(cmd: PluginsCmd) -> Result<()> {
    match cmd {
        PluginsCmd::List { plugins: paths } => {
            println!("built-in laws (parameters from the material table):");
            for b in plugins::builtins() {
                println!(
                    "  {:<22} history slots {}  reads: {}",
                    b.name, b.history_len, b.reads
                );
            }
            println!(
                "  compose: plugin:PATH, plugin:PATH+rolling, plugin:PATH+cdt, LAW+effect:PATH"
            );
            for p in &paths {
                println!();
                let d = plugins::describe(p).with_context(|| format!("plugin `{p}`"))?;
                print!("{d}");
            }
            Ok(())
        }
        PluginsCmd::Check { path, params } => {
            let r = plugins::check(&path, &params).with_context(|| format!("plugin `{path}`"))?;
            print!("{r}");
            if !r.passed() {
                bail!("plugin `{path}` failed its sanity check");
            }
            Ok(())
        }
        PluginsCmd::Bench {
            law,
            variant,
            threads,
            steps,
            settle_steps,
            rounds,
        } => {
            let v = bench::Variant::parse(&variant)?;
            let r =
                bench::sheared_box_ab(v, &law, threads, settle_steps, steps, rounds, &mut |m| {
                    eprintln!("{m}")
                })?;
            let (a, b) = (bench::median(&r.compiled), bench::median(&r.spec));
            let range = |x: &[f64]| {
                let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = x.iter().copied().fold(0.0, f64::max);
                format!("{lo:.3}-{hi:.3}")
            };
            println!("variant={variant}");
            println!("steps={steps}");
            println!("rounds={rounds}");
            println!("contacts={}", r.contacts);
            println!("compiled_median_s={a:.4}");
            println!("compiled_range_s={}", range(&r.compiled));
            println!("spec_median_s={b:.4}");
            println!("spec_range_s={}", range(&r.spec));
            println!("spec_over_compiled={:.4}", b / a);
            Ok(())
        }
    }
}
