//! `recorder`: subscribes over DDS to the graph's topics (all of them, or a list), as
//! `ros2 bag record` does, and writes a rosbag2 bag (metadata.yaml and MCAP).
//!
//! - Lossless: it is one of the graph's observers (`graph.observers`), so every publisher
//!   waits for it before its first message; it checks every data topic's steps and stops
//!   with an error, loudly, if one is missing.
//! - Deterministic in lockstep: messages are written in the order of their stamps (sim
//!   time) and, within a step, of the topics, and logged at their sim-time stamps, so the
//!   same scenario and seed give the same bag, byte for byte.
//! - Crash-safe: a chunk is closed and pushed to the file every `flush_period_s` of sim
//!   (or wall) time, so a SIGKILL loses at most that much of what the recorder had written
//!   plus what was still in flight to it; SIGINT and SIGTERM finish the
//!   file (summary, indexes, footer) and `metadata.yaml`. `damp-by-wire bag-recover`
//!   rebuilds a killed recording.
//! - A directory that cannot be written, or a write that fails (disk full), is an error at
//!   once, and the node exits non-zero, which stops the launcher's graph.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::pin::Pin;

use anyhow::{Context, Result, bail};
use dbw_bag::metadata::QosProfile;
use dbw_bag::{BagOptions, BagWriter, Compression, cdr};
use dbw_msgs as msg;
use dbw_physics::params::{Check, Validate};
use futures::stream::{Stream, StreamExt, select_all};
use ros2_client::log::LogLevel;
use serde::{Deserialize, Serialize};

use crate::lockstep::{Shutdown, wall_stamp};
use crate::runtime::{DATA_DEPTH, In, Mode, NodeRuntime, clock_qos, data_qos};
use crate::topics::{GraphMessage, GraphTopic};

/// The recorder's parameters (section `recorder`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderParams {
    /// The bag directory to create (it must not exist, or be empty).
    pub output_dir: String,
    /// Topics to record (names as in the graph, e.g. `car_state`, `/clock`); empty: all of
    /// the graph's topics.
    pub topics: Vec<String>,
    /// Time between chunk flushes [s] (sim time in lockstep): what a SIGKILL can lose of
    /// what the recorder had written (plus what was in flight to it).
    pub flush_period_s: f64,
    /// Target uncompressed chunk size [bytes].
    pub chunk_size_bytes: u64,
    /// Chunk compression: `zstd` or `none`.
    pub compression: String,
}

impl Validate for RecorderParams {
    fn validate(&self, c: &mut Check) {
        c.that(
            "output_dir",
            !self.output_dir.trim().is_empty(),
            "\"\"",
            "the bag directory to create",
        );
        for t in &self.topics {
            c.that(
                "topics",
                GraphTopic::parse(t).is_some(),
                t,
                "topics of the graph: road_profile, car_state, damper_command, damper_state, /clock",
            );
        }
        c.positive("flush_period_s", self.flush_period_s);
        c.that(
            "chunk_size_bytes",
            (1024..=(1 << 30)).contains(&self.chunk_size_bytes),
            self.chunk_size_bytes,
            "1 KiB to 1 GiB",
        );
        c.that(
            "compression",
            matches!(self.compression.as_str(), "zstd" | "none"),
            &self.compression,
            "zstd or none",
        );
    }
}

fn live(_key: &str) -> bool {
    false
}

/// One message as taken from DDS.
struct Received {
    topic: GraphTopic,
    step: Option<u64>,
    stamp_ns: u64,
    data: Vec<u8>,
}

type Incoming<'a> = Pin<Box<dyn Stream<Item = Result<Received>> + 'a>>;

fn stream_of<M: GraphMessage>(topic: GraphTopic, input: &In<M>) -> Incoming<'_> {
    Box::pin(futures::stream::unfold(input, move |input| async move {
        let item = input
            .next()
            .await
            .map_err(anyhow::Error::from)
            .and_then(|m| {
                let data = cdr::encode(&m).context("cannot serialise a message")?;
                Ok(Received {
                    topic,
                    step: m.step(),
                    stamp_ns: u64::try_from(m.stamp().as_nanos()).unwrap_or(0),
                    data,
                })
            });
        Some((item, input))
    }))
}

/// Runs the node.
pub async fn run(args: Vec<String>) -> Result<()> {
    let (mut rt, cfg) = NodeRuntime::start::<RecorderParams>("recorder", args, live)?;
    let h = cfg.shared.control_period_s;
    let n = cfg.shared.steps();
    let topics: Vec<GraphTopic> = if cfg.own.topics.is_empty() {
        GraphTopic::ALL.to_vec()
    } else {
        let mut t: Vec<GraphTopic> = cfg
            .own
            .topics
            .iter()
            .filter_map(|t| GraphTopic::parse(t))
            .collect();
        t.sort();
        t.dedup();
        t
    };
    let dir = PathBuf::from(&cfg.own.output_dir);
    let options = BagOptions {
        compression: if cfg.own.compression == "none" {
            Compression::None
        } else {
            Compression::Zstd
        },
        chunk_size_bytes: cfg.own.chunk_size_bytes,
        ..Default::default()
    };
    // The bag is created before anything else, so that an unwritable directory stops the
    // graph before step 0.
    let mut bag = BagWriter::create(&dir, &options)?;
    let mut custom = BTreeMap::new();
    custom.insert("control_period_s".to_string(), format!("{h:?}"));
    custom.insert(
        "settle_time_s".to_string(),
        format!("{:?}", cfg.shared.settle_time_s),
    );
    custom.insert(
        "duration_s".to_string(),
        format!("{:?}", cfg.shared.duration_s),
    );
    custom.insert(
        "mode".to_string(),
        match cfg.graph.mode {
            Mode::Lockstep => "lockstep".into(),
            Mode::Realtime => "realtime".into(),
        },
    );
    custom.insert("namespace".to_string(), rt.namespace().to_string());
    let custom_text = serde_norway::to_string(&custom).unwrap_or_default();
    std::fs::write(dir.join("custom_data.yaml"), custom_text)
        .with_context(|| format!("cannot write {}", dir.join("custom_data.yaml").display()))?;
    let qos = [QosProfile::reliable(DATA_DEPTH as u32)];
    let clock_qos_meta = [QosProfile::best_effort(crate::runtime::CLOCK_WRITER_DEPTH)];
    let mut ids = BTreeMap::new();
    for t in &topics {
        let name = rt.topic_name(t.name());
        let q: &[QosProfile] = if *t == GraphTopic::Clock {
            &clock_qos_meta
        } else {
            &qos
        };
        ids.insert(
            *t,
            bag.add_topic(&name, &t.type_name(), &t.schema_text(), q)?,
        );
    }
    // In lockstep /clock is t_k at every step by the protocol, and it is best effort on
    // the wire (a sample can be lost under load): the recorder writes it from the steps of
    // the data topics, so that the bag is complete and the same for the same seed. It
    // subscribes to every data topic, recorded or not: it is an observer of the graph
    // (`graph.observers`), and every publisher counts it as one of its readers.
    let data_topics = topics.iter().any(|t| *t != GraphTopic::Clock);
    // The steps the plant publishes /clock at (graph.clock_period_steps).
    let clock_period = u64::from(cfg.graph.clock_period_steps);
    let on_clock_grid =
        |stamp_ns: u64| (stamp_ns as f64 / (h * 1e9)).round() as u64 % clock_period == 0;
    let synthesise_clock =
        cfg.graph.mode == Mode::Lockstep && data_topics && topics.contains(&GraphTopic::Clock);
    let wants = |t: GraphTopic| {
        if t == GraphTopic::Clock {
            topics.contains(&t) && !synthesise_clock
        } else {
            true
        }
    };
    let road = wants(GraphTopic::Road)
        .then(|| rt.subscription::<msg::RoadProfile>(GraphTopic::Road.name(), &data_qos()))
        .transpose()?;
    let state = wants(GraphTopic::State)
        .then(|| rt.subscription::<msg::CarState>(GraphTopic::State.name(), &data_qos()))
        .transpose()?;
    let stroke = wants(GraphTopic::Stroke)
        .then(|| rt.subscription::<msg::DamperStroke>(GraphTopic::Stroke.name(), &data_qos()))
        .transpose()?;
    let command = wants(GraphTopic::Command)
        .then(|| rt.subscription::<msg::DamperCommand>(GraphTopic::Command.name(), &data_qos()))
        .transpose()?;
    let damper = wants(GraphTopic::Damper)
        .then(|| rt.subscription::<msg::DamperState>(GraphTopic::Damper.name(), &data_qos()))
        .transpose()?;
    let clock = wants(GraphTopic::Clock)
        .then(|| rt.subscription::<msg::Clock>(GraphTopic::Clock.name(), &clock_qos()))
        .transpose()?;
    let mut streams: Vec<Incoming<'_>> = Vec::new();
    if let Some(i) = &road {
        streams.push(stream_of(GraphTopic::Road, i));
    }
    if let Some(i) = &state {
        streams.push(stream_of(GraphTopic::State, i));
    }
    if let Some(i) = &stroke {
        streams.push(stream_of(GraphTopic::Stroke, i));
    }
    if let Some(i) = &command {
        streams.push(stream_of(GraphTopic::Command, i));
    }
    if let Some(i) = &damper {
        streams.push(stream_of(GraphTopic::Damper, i));
    }
    if let Some(i) = &clock {
        streams.push(stream_of(GraphTopic::Clock, i));
    }
    let mut incoming = select_all(streams);
    let mut shutdown = Shutdown::new()?;
    rt.log(
        LogLevel::Info,
        &format!(
            "recording {} to {} ({:?} mode, {n} steps)",
            topics
                .iter()
                .map(|t| rt.topic_name(t.name()))
                .collect::<Vec<_>>()
                .join(", "),
            dir.display(),
            cfg.graph.mode
        ),
    );
    let mut state_of: BTreeMap<GraphTopic, TopicProgress> = topics
        .iter()
        .map(|t| (*t, TopicProgress::default()))
        .collect();
    let mut pending: BTreeMap<(u64, GraphTopic), Vec<u8>> = BTreeMap::new();
    let flush_ns = (cfg.own.flush_period_s * 1e9).round() as u64;
    let mut next_flush_ns = flush_ns;
    let last_stamp_ns = ((n.saturating_sub(1)) as f64 * h * 1e9).round() as u64;
    let idle =
        std::time::Duration::from_secs_f64(cfg.graph.start_timeout_s + cfg.graph.step_timeout_s);
    let started = std::time::Instant::now();
    let mut interrupted = false;
    let mut complete = false;
    loop {
        let item = tokio::select! {
            item = incoming.next() => item,
            _ = shutdown.recv() => { interrupted = true; break; }
            _ = tokio::time::sleep(idle) => {
                rt.log(LogLevel::Warn, &format!("no message for {} s: finishing the bag", idle.as_secs_f64()));
                break;
            }
        };
        let Some(item) = item else { break };
        let r = item?;
        if !topics.contains(&r.topic) {
            // Observed, not recorded.
            continue;
        }
        let progress = state_of.get_mut(&r.topic).context("a topic not recorded")?;
        // In lockstep every data topic carries consecutive steps. In real time only the
        // road and the plant number their own messages; a command or damper state carries
        // the step of the car state it answered, which a timer-driven node may repeat or
        // skip without anything being lost, so those are counted, not checked.
        let numbered_by_its_publisher = cfg.graph.mode == Mode::Lockstep
            || matches!(
                r.topic,
                GraphTopic::Road | GraphTopic::State | GraphTopic::Stroke
            );
        if let Some(step) = r.step.filter(|_| numbered_by_its_publisher) {
            let expected = progress.next_step;
            if step != expected && cfg.graph.mode == Mode::Lockstep {
                bail!(
                    "LOST MESSAGES on {}: expected step {expected}, received step {step}; the bag would be incomplete",
                    rt.topic_name(r.topic.name())
                );
            }
            if step < expected {
                progress.gaps += 1;
            } else if step > expected {
                progress.gaps += step - expected;
                rt.log(
                    LogLevel::Error,
                    &format!(
                        "FALLING BEHIND: {} steps missing on {} before step {step}",
                        step - expected,
                        rt.topic_name(r.topic.name())
                    ),
                );
            }
            progress.next_step = step + 1;
        }
        progress.last_stamp_ns = Some(r.stamp_ns);
        progress.count += 1;
        let id = ids[&r.topic];
        match cfg.graph.mode {
            Mode::Lockstep => {
                pending.insert((r.stamp_ns, r.topic), r.data);
                if synthesise_clock {
                    if on_clock_grid(r.stamp_ns) {
                        let clock = msg::Clock {
                            clock: msg::Time::from_nanos(
                                i64::try_from(r.stamp_ns).unwrap_or(i64::MAX),
                            ),
                        };
                        pending
                            .entry((r.stamp_ns, GraphTopic::Clock))
                            .or_insert(cdr::encode(&clock).context("cannot serialise /clock")?);
                    }
                    // The clock is known up to this step either way: no tick can come
                    // between two steps.
                    if let Some(p) = state_of.get_mut(&GraphTopic::Clock) {
                        p.last_stamp_ns =
                            Some(p.last_stamp_ns.map_or(r.stamp_ns, |s| s.max(r.stamp_ns)));
                    }
                }
                // Every topic delivers in stamp order, so nothing older than the slowest
                // topic's last stamp can still come.
                // Until every topic has delivered once, nothing is known to be complete.
                let watermark = state_of
                    .values()
                    .map(|p| p.last_stamp_ns)
                    .collect::<Option<Vec<u64>>>()
                    .and_then(|v| v.into_iter().min());
                while let Some(entry) = pending.first_entry() {
                    if watermark.is_none_or(|w| entry.key().0 > w) {
                        break;
                    }
                    let ((stamp, topic), data) = entry.remove_entry();
                    bag.write(ids[&topic], stamp, stamp, &data)?;
                    if stamp >= next_flush_ns {
                        bag.flush()?;
                        next_flush_ns = stamp + flush_ns;
                    }
                }
                let done = state_of.iter().all(|(t, p)| match t {
                    GraphTopic::Clock => p.last_stamp_ns == Some(last_stamp_ns),
                    _ => p.next_step >= n,
                });
                if done {
                    complete = true;
                    break;
                }
            }
            Mode::Realtime => {
                let now = u64::try_from(wall_stamp().as_nanos()).unwrap_or(0);
                bag.write(id, now, r.stamp_ns, &r.data)?;
                if started.elapsed().as_secs_f64() * 1e9 >= next_flush_ns as f64 {
                    bag.flush()?;
                    next_flush_ns += flush_ns;
                }
            }
        }
    }
    for ((stamp, topic), data) in std::mem::take(&mut pending) {
        bag.write(ids[&topic], stamp, stamp, &data)?;
    }
    // In real time nothing marks the end of a run but the steps the road and the plant
    // number themselves: a tail that never came is lost too (seen when a stopped and
    // resumed plant's DDS thread had died: README, known limitations).
    if cfg.graph.mode == Mode::Realtime {
        for (topic, p) in state_of.iter_mut() {
            if matches!(
                topic,
                GraphTopic::Road | GraphTopic::State | GraphTopic::Stroke
            ) && p.next_step < n
            {
                p.gaps += n - p.next_step;
                rt.log(
                    LogLevel::Error,
                    &format!(
                        "FALLING BEHIND: the last {} of {n} steps of {} never arrived",
                        n - p.next_step,
                        rt.topic_name(topic.name())
                    ),
                );
            }
        }
    }
    let counts = bag.counts();
    let summary = bag.finish(custom)?;
    let gaps: u64 = state_of.values().map(|p| p.gaps).sum();
    rt.log(
        if gaps > 0 {
            LogLevel::Error
        } else {
            LogLevel::Info
        },
        &format!(
            "bag {} finished{}: {} messages ({}); {gaps} missing",
            summary.dir.display(),
            if interrupted { " on a signal" } else { "" },
            counts.values().sum::<u64>(),
            counts
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    if gaps > 0 {
        bail!("the recording missed {gaps} messages");
    }
    // In lockstep a bag is complete when every topic reached the last step; a recorder
    // stopped before that (a signal of its own, the graph stalling) has finished a valid
    // but partial bag, and says so with its exit status, which stops the launcher's run.
    if cfg.graph.mode == Mode::Lockstep && !complete {
        bail!(
            "the recording stopped before the run ended{}: the bag holds {} of {n} steps",
            if interrupted { " (signal)" } else { "" },
            state_of
                .iter()
                .filter(|(t, _)| **t != GraphTopic::Clock)
                .map(|(_, p)| p.next_step)
                .min()
                .unwrap_or(0)
        );
    }
    Ok(())
}

#[derive(Debug, Default)]
struct TopicProgress {
    next_step: u64,
    last_stamp_ns: Option<u64>,
    count: u64,
    gaps: u64,
}
