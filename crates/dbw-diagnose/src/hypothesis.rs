//! A hypothesis: the model of `params/` with some effects of the library switched on at
//! given sizes, and the block replays it predicts.

use dbw_physics::damper::DamperModel;
use dbw_physics::effects::{Block, EffectInfo, EffectSectionsMut, EffectSetting};
use dbw_physics::params::VehicleParams;
use dbw_physics::runner::Scenario;

use crate::replay::{self, BlockReplay, StrokeFrom};
use crate::series::Series;

/// The model with effects.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// The scenario, its `effects` sections filled in.
    pub scenario: Scenario,
    /// The effects added to the nominal model, with their sizes.
    pub effects: Vec<EffectSetting>,
}

impl Hypothesis {
    /// The nominal model: the scenario as loaded (its own effects, if its files set any,
    /// are part of it).
    pub fn nominal(scenario: &Scenario) -> Hypothesis {
        Hypothesis {
            scenario: scenario.clone(),
            effects: Vec::new(),
        }
    }

    /// This hypothesis with `setting` added (or replacing the same effect's size).
    pub fn with(&self, setting: EffectSetting) -> Hypothesis {
        let mut h = self.clone();
        h.effects.retain(|e| e.info.name != setting.info.name);
        h.effects.push(setting);
        h.rebuild(&self.base_scenario());
        h
    }

    /// The scenario without the added effects.
    fn base_scenario(&self) -> Scenario {
        let mut sc = self.scenario.clone();
        for e in &self.effects {
            clear(&mut sc, e.info);
        }
        sc
    }

    fn rebuild(&mut self, base: &Scenario) {
        let mut sc = base.clone();
        for e in &self.effects {
            e.apply(&mut EffectSectionsMut {
                damper: &mut sc.damper.effects,
                plant: &mut sc.vehicle.effects,
            });
        }
        self.scenario = sc;
    }

    /// The damper model (None for a combination of effects the model cannot build).
    pub fn damper_model(&self) -> Option<DamperModel> {
        DamperModel::new(&self.scenario.damper).ok()
    }

    /// The damper's RK4 sub-steps per exchange step.
    pub fn damper_substeps(&self) -> u32 {
        self.scenario.damper.integration_substeps
    }

    /// The vehicle with its plant and sensor effects.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.scenario.vehicle
    }

    /// The sensor delay [s] (0 without one).
    pub fn state_delay_s(&self) -> f64 {
        self.scenario
            .vehicle
            .effects
            .state_delay
            .as_ref()
            .map_or(0.0, |e| e.delay_s)
    }

    /// The replays of `blocks` on `series` (advanced by the sensor delay first), as far as
    /// the end of `range` (the plant's one-step predictions over `range` only).
    pub fn replay(
        &self,
        series: &Series,
        blocks: &[Block],
        from: StrokeFrom,
        range: &std::ops::Range<usize>,
    ) -> Vec<BlockReplay> {
        let until = range.end;
        let delay = self.state_delay_s();
        let shifted;
        let s = if delay > 0.0 {
            shifted = series.with_state_advanced(delay);
            &shifted
        } else {
            series
        };
        let model = self.damper_model();
        let mut out = Vec::new();
        for b in blocks {
            let r = match (b, &model) {
                (Block::Controller, _) => replay::controller(s, &self.scenario.controller, until),
                (Block::Drive, Some(m)) => {
                    replay::drive(series, m, self.damper_substeps(), from, until)
                }
                (Block::Damper, Some(m)) => {
                    replay::damper(s, m, self.damper_substeps(), from, until)
                }
                (Block::Plant, _) => replay::plant(s, self.vehicle(), range.start, until),
                _ => None,
            };
            out.extend(r);
        }
        out
    }
}

/// Switches the effect `info` off in `sc`.
fn clear(sc: &mut Scenario, info: &EffectInfo) {
    info.clear_in(&mut EffectSectionsMut {
        damper: &mut sc.damper.effects,
        plant: &mut sc.vehicle.effects,
    });
}

/// The blocks whose replays an effect changes (its declaration's footprint).
pub fn footprint(info: &EffectInfo) -> Vec<Block> {
    info.footprint.to_vec()
}
