//! The scenario flags shared by the commands that run the car, turned into parameter
//! files and overrides for [`Scenario::load`].

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_physics::params::{ControlLaw, DamperKind, RoadKind, node};
use dbw_physics::runner::Scenario;

pub use dbw_physics::params::{DEFAULT_FILES, default_params_dir};

/// Flags that choose a scenario.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Damper: passive, mrd or fd [default: from the parameter files].
    #[arg(long)]
    pub damper: Option<String>,
    /// Controller: passive, vsc or fuzzy, or a classic semi-active law (skyhook,
    /// groundhook, add, skyhook_add) [default: fuzzy for mrd and fd, passive for the
    /// passive damper].
    #[arg(long)]
    pub controller: Option<String>,
    /// Road: A or good, B or poor, sine, or an ISO 8608 class iso8608:A to iso8608:H
    /// [default: from the parameter files].
    #[arg(long)]
    pub road: Option<String>,
    /// Vehicle speed [km/h] [default: from the parameter files].
    #[arg(long = "speed-kmh", allow_negative_numbers = true)]
    pub speed_kmh: Option<f64>,
    /// Simulated time [s] [default: from the parameter files].
    #[arg(long = "duration-s", allow_negative_numbers = true)]
    pub duration_s: Option<f64>,
    /// Road seed [default: from the parameter files].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Extra parameter files read after the project's own (later files win).
    #[arg(long, num_args = 1..)]
    pub params: Vec<PathBuf>,
    /// Read only the files given with --params, not the project's defaults.
    #[arg(long = "no-default-params")]
    pub no_default_params: bool,
    /// Directory of the project's parameter files [default: DBW_PARAMS_DIR or the
    /// source tree's params/].
    #[arg(long = "params-dir")]
    pub params_dir: Option<PathBuf>,
    /// One parameter override, NODE.KEY:=VALUE (for example
    /// damper.passive.damping_n_s_per_m:=2000, or simulation.control_period_s:=0.0005 for
    /// the shared section); repeatable.
    #[arg(long = "set", value_name = "NODE.KEY:=VALUE")]
    pub set: Vec<String>,
}

impl ScenarioArgs {
    /// The parameter files to read, in order.
    pub fn files(&self) -> Vec<PathBuf> {
        let dir = self.params_dir.clone().unwrap_or_else(default_params_dir);
        let mut files: Vec<PathBuf> = if self.no_default_params {
            Vec::new()
        } else {
            DEFAULT_FILES.iter().map(|f| dir.join(f)).collect()
        };
        files.extend(self.params.iter().cloned());
        files
    }

    /// The overrides the flags stand for, as (node, "key:=value").
    pub fn overrides(&self) -> Result<Vec<(&'static str, String)>> {
        let mut out = Vec::new();
        let damper = match &self.damper {
            Some(text) => Some(
                DamperKind::parse(text)
                    .with_context(|| format!("--damper `{text}`: expected passive, mrd or fd"))?,
            ),
            None => None,
        };
        if let Some(kind) = damper {
            out.push((node::DAMPER, format!("damper_type:={}", kind.as_str())));
            out.push((node::CONTROLLER, format!("actuator:={}", kind.as_str())));
        }
        let law = match &self.controller {
            Some(text) => Some(ControlLaw::parse(text).with_context(|| {
                format!("--controller `{text}`: expected passive, vsc, fuzzy, skyhook, groundhook, add or skyhook_add")
            })?),
            None => match damper {
                Some(DamperKind::Passive) => Some(ControlLaw::Passive),
                Some(_) => Some(ControlLaw::Fuzzy),
                None => None,
            },
        };
        if let Some(law) = law {
            out.push((node::CONTROLLER, format!("law:={}", law.as_str())));
        }
        if let Some(text) = &self.road {
            let kind = RoadKind::parse(text).with_context(|| {
                format!(
                    "--road `{text}`: expected A, B, good, poor, sine or iso8608:A to iso8608:H"
                )
            })?;
            out.push((node::ROAD, format!("profile:={}", kind.as_str())));
        }
        if let Some(v) = self.speed_kmh {
            out.push((node::ROAD, format!("speed_kmh:={v:?}")));
        }
        if let Some(d) = self.duration_s {
            // A shared key: set through the plant's set, which the shared section is read from.
            out.push((node::PLANT, format!("duration_s:={d:?}")));
        }
        if let Some(seed) = self.seed {
            out.push((node::ROAD, format!("seed:={seed}")));
        }
        for text in &self.set {
            let (target, rest) = text
                .split_once('.')
                .with_context(|| format!("--set `{text}`: expected NODE.KEY:=VALUE"))?;
            // The shared `/**` parameters are read through the plant's set.
            let target = match target {
                "simulation" => Some(node::PLANT),
                other => [node::ROAD, node::PLANT, node::DAMPER, node::CONTROLLER]
                    .into_iter()
                    .find(|n| *n == other),
            };
            let Some(target) = target else {
                bail!(
                    "--set `{text}`: the node must be one of simulation, road_generator, quarter_car, damper, controller"
                );
            };
            out.push((target, rest.to_string()));
        }
        Ok(out)
    }

    /// Loads the scenario.
    pub fn scenario(&self) -> Result<Scenario> {
        let overrides = self.overrides()?;
        let borrowed: Vec<(&str, String)> =
            overrides.iter().map(|(n, t)| (*n, t.clone())).collect();
        let scenario = Scenario::load(&self.files(), &borrowed)?;
        for line in scenario.calibration_mismatches() {
            eprintln!("damp-by-wire: warning: {line}");
        }
        Ok(scenario)
    }
}
