//! `player`: publishes recorded topics from a bag, so that a recorded road, command stream
//! or car state drives the graph in place of the node that made it.
//!
//! Lockstep: the recorded messages keep their steps and sim-time stamps. Once each topic
//! has its readers, the player publishes the first `lead_steps` steps, then keeps
//! `lead_steps` ahead of the graph, which it follows on `pace_topic` (`/clock` by default;
//! a data topic such as `damper_state` when the player stands in for the plant). Real
//! time: one step per wall-clock tick.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use dbw_bag::Bag;
use dbw_msgs as msg;
use dbw_physics::params::{Check, Validate};
use ros2_client::log::LogLevel;
use serde::{Deserialize, Serialize};

use crate::lockstep::{Shutdown, linger};
use crate::runtime::{In, Mode, NodeRuntime, Out, clock_qos, clock_writer_qos, data_qos};
use crate::topics::{GraphMessage, GraphTopic};

/// The player's parameters (section `player`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlayerParams {
    /// The bag directory.
    pub bag: String,
    /// Topics to publish (graph names, e.g. `road_profile`).
    pub topics: Vec<String>,
    /// The topic that shows how far the graph is: `/clock` or a data topic.
    pub pace_topic: String,
    /// Steps published ahead of the graph.
    pub lead_steps: u32,
}

impl Validate for PlayerParams {
    fn validate(&self, c: &mut Check) {
        c.that(
            "bag",
            !self.bag.trim().is_empty(),
            "\"\"",
            "a bag directory",
        );
        c.that(
            "topics",
            !self.topics.is_empty(),
            "[]",
            "at least one topic to play",
        );
        for t in &self.topics {
            c.that(
                "topics",
                GraphTopic::parse(t).is_some(),
                t,
                "topics of the graph: road_profile, car_state, damper_command, damper_state, /clock",
            );
        }
        c.that(
            "pace_topic",
            GraphTopic::parse(&self.pace_topic).is_some(),
            &self.pace_topic,
            "a topic of the graph",
        );
        c.count_within("lead_steps", self.lead_steps.into(), 1, 100_000);
    }
}

fn live(_key: &str) -> bool {
    false
}

/// One topic's recorded messages and where the player is in them.
struct Track<M: GraphMessage> {
    out: Out<M>,
    messages: Vec<M>,
    next: usize,
}

impl<M: GraphMessage> Track<M> {
    /// Publishes every message whose step is below `limit` (by position for `/clock`).
    fn publish_until(&mut self, limit: u64) -> Result<()> {
        while self.next < self.messages.len() {
            let m = &self.messages[self.next];
            let step = m.step().unwrap_or(self.next as u64);
            if step >= limit {
                break;
            }
            self.out.publish(m.clone())?;
            self.next += 1;
        }
        Ok(())
    }

    fn done(&self) -> bool {
        self.next >= self.messages.len()
    }
}

/// The tracks of the topics being played.
#[derive(Default)]
struct Tracks {
    road: Option<Track<msg::RoadProfile>>,
    state: Option<Track<msg::CarState>>,
    stroke: Option<Track<msg::DamperStroke>>,
    command: Option<Track<msg::DamperCommand>>,
    damper: Option<Track<msg::DamperState>>,
    clock: Option<Track<msg::Clock>>,
}

impl Tracks {
    fn publish_until(&mut self, limit: u64) -> Result<()> {
        if let Some(t) = &mut self.road {
            t.publish_until(limit)?;
        }
        if let Some(t) = &mut self.state {
            t.publish_until(limit)?;
        }
        if let Some(t) = &mut self.stroke {
            t.publish_until(limit)?;
        }
        if let Some(t) = &mut self.command {
            t.publish_until(limit)?;
        }
        if let Some(t) = &mut self.damper {
            t.publish_until(limit)?;
        }
        if let Some(t) = &mut self.clock {
            t.publish_until(limit)?;
        }
        Ok(())
    }

    fn done(&self) -> bool {
        self.road.as_ref().is_none_or(Track::done)
            && self.state.as_ref().is_none_or(Track::done)
            && self.stroke.as_ref().is_none_or(Track::done)
            && self.command.as_ref().is_none_or(Track::done)
            && self.damper.as_ref().is_none_or(Track::done)
            && self.clock.as_ref().is_none_or(Track::done)
    }
}

fn load<M: GraphMessage>(
    rt: &mut NodeRuntime,
    bag: &Bag,
    bag_ns: &str,
    topic: GraphTopic,
) -> Result<(Track<M>, usize)> {
    let recorded = if topic.name().starts_with('/') {
        topic.name().to_string()
    } else if bag_ns == "/" {
        format!("/{}", topic.name())
    } else {
        format!("{bag_ns}/{}", topic.name())
    };
    let messages: Vec<M> = bag.decode(&recorded)?;
    if messages.is_empty() {
        bail!("the bag has no messages on {recorded}");
    }
    let qos = if topic == GraphTopic::Clock {
        clock_writer_qos()
    } else {
        data_qos()
    };
    let out = rt.publisher::<M>(topic.name(), &qos)?;
    let n = messages.len();
    Ok((
        Track {
            out,
            messages,
            next: 0,
        },
        n,
    ))
}

/// The one topic the player follows the graph on.
enum Pace {
    Clock(In<msg::Clock>),
    Road(In<msg::RoadProfile>),
    State(In<msg::CarState>),
    Stroke(In<msg::DamperStroke>),
    Command(In<msg::DamperCommand>),
    Damper(In<msg::DamperState>),
}

impl Pace {
    fn subscribe(rt: &mut NodeRuntime, topic: GraphTopic) -> Result<Pace> {
        Ok(match topic {
            GraphTopic::Clock => Pace::Clock(rt.subscription(topic.name(), &clock_qos())?),
            GraphTopic::Road => Pace::Road(rt.subscription(topic.name(), &data_qos())?),
            GraphTopic::State => Pace::State(rt.subscription(topic.name(), &data_qos())?),
            GraphTopic::Stroke => Pace::Stroke(rt.subscription(topic.name(), &data_qos())?),
            GraphTopic::Command => Pace::Command(rt.subscription(topic.name(), &data_qos())?),
            GraphTopic::Damper => Pace::Damper(rt.subscription(topic.name(), &data_qos())?),
        })
    }

    /// The step of the next message on the pace topic.
    async fn next_step(&self, h: f64) -> Result<u64> {
        Ok(match self {
            Pace::Clock(i) => (i.next().await?.clock.as_seconds() / h).round() as u64,
            Pace::Road(i) => i.next().await?.step,
            Pace::State(i) => i.next().await?.step,
            Pace::Stroke(i) => i.next().await?.step,
            Pace::Command(i) => i.next().await?.step,
            Pace::Damper(i) => i.next().await?.step,
        })
    }
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<PlayerParams>("player", args, live)?;
    let h = cfg.shared.control_period_s;
    let path = PathBuf::from(&cfg.own.bag);
    let bag = Bag::open(&path).with_context(|| format!("cannot play {}", path.display()))?;
    let bag_ns = bag.custom("namespace").unwrap_or("/").to_string();
    let mut tracks = Tracks::default();
    let mut counts = BTreeMap::new();
    let topics: Vec<GraphTopic> = cfg
        .own
        .topics
        .iter()
        .filter_map(|t| GraphTopic::parse(t))
        .collect();
    for t in &topics {
        let n = match t {
            GraphTopic::Road => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.road = Some(tr);
                n
            }
            GraphTopic::State => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.state = Some(tr);
                n
            }
            GraphTopic::Stroke => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.stroke = Some(tr);
                n
            }
            GraphTopic::Command => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.command = Some(tr);
                n
            }
            GraphTopic::Damper => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.damper = Some(tr);
                n
            }
            GraphTopic::Clock => {
                let (tr, n) = load(&mut rt, &bag, &bag_ns, *t)?;
                tracks.clock = Some(tr);
                n
            }
        };
        counts.insert(rt.topic_name(t.name()), n);
    }
    // In lockstep a bag shorter than the run would stall the graph at its end: said at
    // once, here. (In real time the messages follow the wall clock, not the steps.)
    let steps = cfg.shared.steps();
    let short: Vec<String> = counts
        .iter()
        .filter(|(topic, n)| {
            // /clock is best effort: a full bag may hold fewer ticks than steps.
            cfg.graph.mode == Mode::Lockstep && !topic.ends_with("/clock") && (**n as u64) < steps
        })
        .map(|(topic, n)| format!("{topic} has {n}"))
        .collect();
    if !short.is_empty() {
        bail!(
            "the bag {} is shorter than the run: {} messages, the run needs {steps} ({} s of {} s steps); shorten --duration-s or record a longer bag",
            path.display(),
            short.join(", "),
            cfg.shared.duration_s,
            h
        );
    }
    rt.log(
        LogLevel::Info,
        &format!(
            "playing {} from {} ({:?} mode)",
            counts
                .iter()
                .map(|(k, v)| format!("{k} ({v} messages)"))
                .collect::<Vec<_>>()
                .join(", "),
            path.display(),
            cfg.graph.mode
        ),
    );
    // The pace subscription exists before the first message goes out, so that the graph
    // cannot run ahead of the player unseen. It is the player's only subscription: any
    // other would count as a reader of someone else's topic.
    let pace_topic = GraphTopic::parse(&cfg.own.pace_topic).context("pace_topic")?;
    let pace = Pace::subscribe(&mut rt, pace_topic)?;
    rt.report_stalls_in(&cfg.graph.result_dir);
    let t = cfg.graph.start_timeout_s;
    // Each topic waits for the readers the graph has of it (the car state: the controller,
    // `graph.state_readers`; the stroke: the damper), plus the observers.
    if let Some(tr) = &tracks.road {
        rt.wait_for_readers(&tr.out, cfg.graph.readers(1), t)
            .await?;
    }
    if let Some(tr) = &tracks.state {
        rt.wait_for_readers(
            &tr.out,
            cfg.graph.readers(cfg.graph.state_readers as usize),
            t,
        )
        .await?;
    }
    if let Some(tr) = &tracks.stroke {
        rt.wait_for_readers(&tr.out, cfg.graph.readers(1), t)
            .await?;
    }
    if let Some(tr) = &tracks.command {
        rt.wait_for_readers(&tr.out, cfg.graph.readers(1), t)
            .await?;
    }
    if let Some(tr) = &tracks.damper {
        rt.wait_for_readers(&tr.out, cfg.graph.readers(1), t)
            .await?;
    }
    let mut shutdown = Shutdown::new()?;
    match cfg.graph.mode {
        Mode::Lockstep => {
            let lead = u64::from(cfg.own.lead_steps);
            tracks.publish_until(lead)?;
            while !tracks.done() {
                let step = tokio::select! {
                    step = pace.next_step(h) => step?,
                    _ = shutdown.recv() => {
                        rt.log(LogLevel::Info, "interrupted");
                        return Ok(());
                    }
                    _ = tokio::time::sleep(std::time::Duration::from_secs_f64(cfg.graph.step_timeout_s)) => {
                        bail!("nothing on {} for {} s", rt.topic_name(pace_topic.name()), cfg.graph.step_timeout_s);
                    }
                };
                tracks.publish_until(step + 1 + lead)?;
            }
        }
        Mode::Realtime => {
            let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(h));
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            let mut k = 0u64;
            while !tracks.done() {
                tokio::select! {
                    _ = tick.tick() => {}
                    _ = shutdown.recv() => return Ok(()),
                }
                k += 1;
                tracks.publish_until(k)?;
            }
        }
    }
    rt.log(LogLevel::Info, "played every message");
    linger(&mut shutdown, cfg.graph.linger_s).await;
    Ok(())
}
