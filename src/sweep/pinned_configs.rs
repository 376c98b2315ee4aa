//! The run configs a sweep trains, resolved once and kept in `DIR/configs/NAME.json`. A sweep
//! file names a preset and the fields it changes; presets are code, and they change between
//! sessions as the project learns (the exploring presets did). A sweep that runs for several
//! sessions must train its last seed with the settings of its first, so the full config is
//! fixed when the sweep starts and read back from then on, whatever the preset has become.

use std::path::{Path, PathBuf};

use mdrl_learn::RunConfig;

use super::layout;
use super::spec::SweepSpec;

/// Where config `name`'s resolved settings are kept.
pub fn config_file(sweep: &Path, name: &str) -> PathBuf {
    sweep.join("configs").join(format!("{name}.json"))
}

/// Config `name`'s settings as pinned in `sweep`, if they were: what `mdrl report` reads a
/// config's training world from without pinning anything itself.
pub fn pinned(sweep: &Path, name: &str) -> Result<Option<RunConfig>, String> {
    read(&config_file(sweep, name))
}

/// Each config's settings (seed 0; a run sets its own): read from `DIR/configs/` where they
/// were pinned, else pinned now. A sweep that started before this existed pins what its first
/// run with a `config.json` trained with, so its later runs match its earlier ones; a config
/// with no run yet pins the preset as it is now. Says so when a preset has changed since.
pub fn pin(spec: &SweepSpec, sweep: &Path) -> Result<Vec<RunConfig>, String> {
    let mut configs = Vec::with_capacity(spec.configs.len());
    for (index, named) in spec.configs.iter().enumerate() {
        let now = spec.run_config(index, 0).map_err(|e| e.to_string())?;
        let file = config_file(sweep, &named.name);
        let pinned = match read(&file)? {
            Some(config) => config,
            None => {
                let config = match first_trained(spec, sweep, &named.name)? {
                    Some(trained) => trained,
                    None => now.clone(),
                };
                layout::write_json(&file, &config)?;
                config
            }
        };
        if pinned != now {
            eprintln!(
                "config {}: its preset or defaults have changed since this sweep started; its runs keep the settings it started with ({})",
                named.name,
                file.display()
            );
        }
        configs.push(pinned);
    }
    Ok(configs)
}

/// A pinned config, if the file exists; a damaged or invalid one is an error naming it.
fn read(file: &Path) -> Result<Option<RunConfig>, String> {
    let text = match std::fs::read_to_string(file) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", file.display())),
    };
    let config: RunConfig =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    config
        .validate()
        .map_err(|e| format!("{}: {e}", file.display()))?;
    Ok(Some(config))
}

/// The config the config's first run on disk trained with, seed set back to 0.
fn first_trained(spec: &SweepSpec, sweep: &Path, name: &str) -> Result<Option<RunConfig>, String> {
    for &seed in &spec.seeds {
        let file = layout::run_dir(sweep, name, seed).join("config.json");
        if let Some(mut config) = read(&file)? {
            config.seed = 0;
            return Ok(Some(config));
        }
    }
    Ok(None)
}
