//! `road_generator`: publishes the road profile (z0 and its rate over the coming step) for
//! the configured road, speed and seed: the road block ([`RoadBlock`]) in the harness's
//! source loop ([`harness::lead`]). Lockstep: once its topic has a reader it publishes
//! samples 0 .. L−1 (L = `graph.road_lead_steps`), then up to sample k + L whenever
//! `/clock` says t_k. Real time: one sample per period on a wall-clock timer.

use anyhow::Result;

use dbw_msgs as msg;
use dbw_msgs::convert::road_to_wire;
use dbw_physics::params::RoadParams;
use dbw_physics::road::RoadGenerator;
use dbw_physics::schedule::RoadBlock;
use dbw_physics::signals::RoadSample;
use ros2_client::log::LogLevel;

use crate::harness::{self, SourceHooks, Tick};
use crate::lockstep::{Shutdown, linger, wall_stamp};
use crate::runtime::{Mode, NodeRuntime, Out, clock_qos, data_qos};

/// No road parameter changes while a road is being generated.
fn live(_key: &str) -> bool {
    false
}

struct Hooks {
    out: Out<msg::RoadProfile>,
}

impl SourceHooks<Option<RoadSample>> for Hooks {
    fn emit(&mut self, tick: Tick, sample: &Option<RoadSample>) -> Result<()> {
        let Some(s) = sample else { return Ok(()) };
        let stamp = match tick.mode {
            Mode::Lockstep => msg::Time::from_seconds(s.time_s),
            Mode::Realtime => wall_stamp(),
        };
        Ok(self.out.publish(road_to_wire(s, stamp))?)
    }
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<RoadParams>("road_generator", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let out = rt.publisher::<msg::RoadProfile>("road_profile", &data_qos())?;
    let clock = rt.subscription::<msg::Clock>("/clock", &clock_qos())?;
    let mut shutdown = Shutdown::new()?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let mut road = RoadBlock::Generator(RoadGenerator::new(&cfg.own, h));
    rt.log(
        LogLevel::Info,
        &format!(
            "road {} at {} km/h, seed {}, {n} steps of {h} s, {:?} mode; waiting for readers of {}",
            cfg.own.profile.as_str(),
            cfg.own.speed_kmh,
            cfg.own.seed,
            cfg.graph.mode,
            out.topic
        ),
    );
    rt.wait_for_readers(&out, cfg.graph.readers(1), cfg.graph.start_timeout_s)
        .await?;
    if cfg.graph.mode == Mode::Lockstep {
        rt.wait_for_writers(&clock, 1, cfg.graph.start_timeout_s)
            .await?;
    }
    let mut hooks = Hooks { out };
    let end = harness::lead(
        &rt,
        &cfg.graph,
        n,
        h,
        &mut road,
        &clock,
        &mut hooks,
        &mut shutdown,
    )
    .await?;
    if !end.interrupted {
        rt.log(LogLevel::Info, &format!("published {n} road samples"));
        linger(&mut shutdown, cfg.graph.linger_s).await;
    }
    Ok(())
}
