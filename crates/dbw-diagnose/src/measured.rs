//! Measured-like runs: the model with effects as the truth, its sensors' noise added, as a
//! car's logger would record it. The truth exchanges between plant and damper ten times
//! per control period (a continuous car; the controller and the sensors at the period),
//! unless asked to run as the lockstep graph does.

use dbw_physics::measurement::{Measurement, SensorNoise};
use dbw_physics::runner::{BlockSet, Scenario, SimError, StepRecord, run_block_set};

/// Plant-damper exchanges per control period of a continuous-like truth: the coupling
/// error of the block scheme falls with the square of the exchange period, to under
/// 0.1 N of damper force here (against the monolithic reference).
pub const CONTINUOUS_EXCHANGES: u32 = 10;

/// How a measured-like run is made.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredOptions {
    /// The sensors' noise.
    pub noise: SensorNoise,
    /// Seed of the noise.
    pub noise_seed: u64,
    /// Whether the controller sees the noisy car state (sensors in the loop) or the noise
    /// is the logger's only.
    pub noise_in_loop: bool,
    /// Plant-damper exchanges per control period (1: as the lockstep graph).
    pub exchanges: u32,
    /// Car-state fields logged quantised: (field, step).
    pub quantised: Vec<(String, f64)>,
}

impl MeasuredOptions {
    /// Noise `noise` from `seed`, logged only, continuous-like truth, nothing quantised.
    pub fn new(noise: SensorNoise, seed: u64) -> Self {
        MeasuredOptions {
            noise,
            noise_seed: seed,
            noise_in_loop: false,
            exchanges: CONTINUOUS_EXCHANGES,
            quantised: Vec::new(),
        }
    }
}

/// Why a measured-like run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum MeasuredError {
    /// The truth would not run.
    #[error(transparent)]
    Sim(#[from] Box<SimError>),
    /// A quantised field the car state does not have.
    #[error("cannot quantise `{0}`: the car state's fields are {fields}", fields = dbw_physics::measurement::QUANTISABLE.join(", "))]
    UnknownField(String),
}

fn sensors(opts: &MeasuredOptions, seed: u64) -> Result<Measurement, MeasuredError> {
    let mut m = Measurement::new(opts.noise, seed);
    for (field, step) in &opts.quantised {
        m = m
            .with_quantised(field, *step)
            .ok_or_else(|| MeasuredError::UnknownField(field.clone()))?;
    }
    Ok(m)
}

/// Runs `truth` and returns its records as measured.
pub fn make_measured(
    truth: &Scenario,
    opts: &MeasuredOptions,
) -> Result<Vec<StepRecord>, MeasuredError> {
    let mut blocks = BlockSet::of(truth)
        .map_err(Box::new)?
        .with_exchange_substeps(opts.exchanges);
    if opts.noise_in_loop {
        // The car state's noise (and quantisation) in the loop; the other channels' noise
        // from its own stream.
        blocks = blocks.with_loop_noise(sensors(opts, opts.noise_seed)?);
    }
    let mut records = Vec::with_capacity(truth.steps() as usize);
    run_block_set(truth, blocks, |r| records.push(*r)).map_err(Box::new)?;
    let mut logger = sensors(opts, opts.noise_seed.wrapping_add(0x9e37_79b9))?;
    Ok(records
        .iter()
        .map(|r| logger.record(r, !opts.noise_in_loop))
        .collect())
}
