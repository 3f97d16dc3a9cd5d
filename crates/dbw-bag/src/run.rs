//! Runs as bags: a run's records written as the recorder writes them, and any bag that
//! holds the graph's topics read back as a [`Trace`], whoever wrote it (the recorder,
//! `ros2 bag record`, the `rosbags` library, a car's logger): steps are paired by the
//! messages' `step` fields, and the period comes from the recorder's metadata or, for a
//! bag without it, from the stamps and the steps.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dbw_msgs::convert::{
    CommandSource, command_from_wire, command_to_wire, damper_from_wire, damper_to_wire,
    road_from_wire, road_to_wire, state_from_wire, state_to_wire,
};
use dbw_msgs::topics::{CLOCK_WRITER_DEPTH, DATA_DEPTH, GraphTopic};
use dbw_msgs::{self as msg, Time};
use dbw_physics::runner::StepRecord;
use dbw_physics::trace::{Trace, TraceStep};

use crate::metadata::QosProfile;
use crate::{Bag, BagError, BagOptions, BagSummary, BagWriter, cdr};

/// How a run is written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunBagOptions {
    /// The graph's namespace (`/` or empty for none).
    pub namespace: String,
    /// Kept in `metadata.yaml`'s `custom_data`.
    pub custom_data: BTreeMap<String, String>,
    /// Storage options.
    pub bag: BagOptions,
    /// The topics to write (None: every topic of the graph).
    pub topics: Option<Vec<GraphTopic>>,
    /// The steps by which a command reaches the damper (`simulation.command_delay_steps`):
    /// the damper record of step k answered the command of step k − d, which its
    /// `command_step` says.
    pub command_delay_steps: u64,
}

fn topic_name(namespace: &str, t: GraphTopic) -> String {
    let name = t.name();
    if name.starts_with('/') {
        return name.to_string();
    }
    let ns = namespace.trim_end_matches('/');
    if ns.is_empty() {
        format!("/{name}")
    } else if ns.starts_with('/') {
        format!("{ns}/{name}")
    } else {
        format!("/{ns}/{name}")
    }
}

fn encode<T: serde::Serialize>(m: &T, topic: &str, index: usize) -> Result<Vec<u8>, BagError> {
    cdr::encode(m).map_err(|e| BagError::Decode {
        topic: topic.to_string(),
        index,
        type_name: String::new(),
        message: e.to_string(),
    })
}

/// Writes `records` (steps of period `period_s`, stamped with sim time t_k) as a rosbag2
/// bag in `dir`, every measured topic of the graph at every step, in the recorder's order:
/// the road, the car state, the command, the damper state, `/clock` (not the plant's
/// stroke channel to the damper: no sensor gives it, see [`GraphTopic::is_measured`]).
pub fn write_run(
    dir: &Path,
    records: &[StepRecord],
    period_s: f64,
    options: &RunBagOptions,
) -> Result<BagSummary, BagError> {
    let mut bag = BagWriter::create(dir, &options.bag)?;
    let data_qos = [QosProfile::reliable(DATA_DEPTH as u32)];
    let clock_qos = [QosProfile::best_effort(CLOCK_WRITER_DEPTH)];
    let mut ids = BTreeMap::new();
    let wanted =
        |t: GraphTopic| t.is_measured() && options.topics.as_ref().is_none_or(|v| v.contains(&t));
    for t in GraphTopic::ALL.into_iter().filter(|t| wanted(*t)) {
        let q: &[QosProfile] = if t == GraphTopic::Clock {
            &clock_qos
        } else {
            &data_qos
        };
        let name = topic_name(&options.namespace, t);
        ids.insert(
            t,
            (
                bag.add_topic(&name, &t.type_name(), &t.schema_text(), q)?,
                name,
            ),
        );
    }
    for (i, r) in records.iter().enumerate() {
        let t_ns = (r.state.step as f64 * period_s * 1e9).round() as u64;
        let stamp = Time::from_nanos(t_ns as i64);
        let mut put = |t: GraphTopic, data: Vec<u8>| -> Result<(), BagError> {
            match ids.get(&t) {
                Some((id, _)) => bag.write(*id, t_ns, t_ns, &data),
                None => Ok(()),
            }
        };
        let name = |t: GraphTopic| topic_name(&options.namespace, t);
        put(
            GraphTopic::Road,
            encode(&road_to_wire(&r.road, stamp), &name(GraphTopic::Road), i)?,
        )?;
        put(
            GraphTopic::State,
            encode(&state_to_wire(&r.state, stamp), &name(GraphTopic::State), i)?,
        )?;
        put(
            GraphTopic::Command,
            encode(
                &command_to_wire(&r.command, stamp),
                &name(GraphTopic::Command),
                i,
            )?,
        )?;
        // The command the record answered, d steps back (the idle demand before: none).
        let answered = r.state.step.saturating_sub(options.command_delay_steps);
        let command = CommandSource {
            step: answered,
            stamp: Time::from_nanos((answered as f64 * period_s * 1e9).round() as i64),
        };
        put(
            GraphTopic::Damper,
            encode(
                &damper_to_wire(&r.damper, stamp, command),
                &name(GraphTopic::Damper),
                i,
            )?,
        )?;
        put(
            GraphTopic::Clock,
            encode(&msg::Clock { clock: stamp }, &name(GraphTopic::Clock), i)?,
        )?;
    }
    bag.finish(options.custom_data.clone())
}

/// A bag read as a trace, with what was found on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRead {
    /// The steps.
    pub trace: Trace,
    /// The namespace the topics were found in (`/` for none).
    pub namespace: String,
    /// `lockstep` or `realtime` when the recorder said so.
    pub mode: Option<String>,
    /// Where the period came from, which topics were missing, steps without a message...
    pub notes: Vec<String>,
}

/// Why a bag cannot be read as a run of the graph.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The bag itself did not open or decode.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// None of the graph's topics is in the bag.
    #[error(
        "{path}: no topic of the suspension graph (car_state, road_profile, damper_command, damper_state) in the bag; it holds: {found}"
    )]
    NoGraphTopics {
        /// The bag.
        path: PathBuf,
        /// The topics it has, with their types.
        found: String,
    },
    /// A topic of the graph's name with another type: a bag of another graph.
    #[error(
        "{path}: topic {topic} has type {found}, expected {expected} (a bag from another graph?)"
    )]
    WrongType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type.
        found: String,
        /// The graph's type.
        expected: String,
    },
    /// The graph's topics appear under several namespaces.
    #[error(
        "{path}: the graph's topics appear in several namespaces ({found}); choose one with --namespace"
    )]
    Ambiguous {
        /// The bag.
        path: PathBuf,
        /// The namespaces.
        found: String,
    },
    /// The period cannot be found.
    #[error("{path}: {message}")]
    Period {
        /// The bag.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A message field with a value the .msg does not define.
    #[error("{path}: {message}")]
    Field {
        /// The bag.
        path: PathBuf,
        /// What.
        message: String,
    },
}

/// Opens `path`: a rosbag2 directory (or its `metadata.yaml`), or a single `.mcap` file.
pub fn open_any(path: &Path) -> Result<Bag, BagError> {
    if path.is_file() && path.extension().is_some_and(|e| e == "mcap") {
        Bag::open_mcap(path)
    } else {
        Bag::open(path)
    }
}

/// Reads the bag at `path` as a trace of the graph in `namespace` (None: wherever its
/// topics are, if that is one place).
pub fn read_trace(path: &Path, namespace: Option<&str>) -> Result<TraceRead, TraceError> {
    let bag = open_any(path)?;
    let mut notes = Vec::new();
    let mut channels: BTreeMap<String, String> = BTreeMap::new();
    for m in &bag.messages {
        channels
            .entry(m.topic.clone())
            .or_insert_with(|| m.type_name.clone());
    }
    let data_topics = [
        GraphTopic::Road,
        GraphTopic::State,
        GraphTopic::Command,
        GraphTopic::Damper,
    ];
    // Namespaces in which a topic of the graph's names appears.
    let mut spaces: BTreeMap<String, usize> = BTreeMap::new();
    for topic in channels.keys() {
        for t in data_topics {
            if let Some(ns) = topic.strip_suffix(t.name())
                && (ns.is_empty() || ns.ends_with('/'))
            {
                let ns = ns.trim_end_matches('/');
                *spaces
                    .entry(if ns.is_empty() { "/".into() } else { ns.into() })
                    .or_default() += 1;
            }
        }
    }
    let ns = match namespace {
        Some(n) => {
            let n = n.trim_end_matches('/');
            if n.is_empty() {
                "/".to_string()
            } else {
                n.to_string()
            }
        }
        None => match spaces.len() {
            0 => {
                return Err(TraceError::NoGraphTopics {
                    path: path.to_path_buf(),
                    found: channels
                        .iter()
                        .map(|(t, ty)| format!("{t} ({ty})"))
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            1 => spaces.keys().next().cloned().unwrap_or_else(|| "/".into()),
            _ => {
                return Err(TraceError::Ambiguous {
                    path: path.to_path_buf(),
                    found: spaces.keys().cloned().collect::<Vec<_>>().join(", "),
                });
            }
        },
    };
    let full = |t: GraphTopic| topic_name(&ns, t);
    // Types first: a topic of our name with another type is a bag of another graph.
    for t in data_topics {
        let name = full(t);
        let bare = name.trim_start_matches('/').to_string();
        let found = channels.get(&name).or_else(|| channels.get(&bare));
        if let Some(ty) = found
            && *ty != t.type_name()
        {
            return Err(TraceError::WrongType {
                path: path.to_path_buf(),
                topic: name,
                found: ty.clone(),
                expected: t.type_name(),
            });
        }
    }
    let decode = |t: GraphTopic| -> Result<Option<Vec<Vec<u8>>>, TraceError> {
        // Topics are matched with or without the leading slash (writers differ).
        let name = full(t);
        let bare = name.trim_start_matches('/').to_string();
        let data: Vec<Vec<u8>> = bag
            .messages
            .iter()
            .filter(|m| m.topic == name || m.topic == bare)
            .map(|m| m.data.clone())
            .collect();
        Ok((!data.is_empty()).then_some(data))
    };
    // The damper states' arrival times: in a real-time run the plant applies, over its step
    // k, the latest damper state that reached it before it published car state k.
    let arrivals = |t: GraphTopic| -> Vec<u64> {
        let name = full(t);
        let bare = name.trim_start_matches('/').to_string();
        bag.messages
            .iter()
            .filter(|m| m.topic == name || m.topic == bare)
            .map(|m| m.log_time_ns)
            .collect()
    };
    let damper_arrivals = arrivals(GraphTopic::Damper);
    let road_arrivals = arrivals(GraphTopic::Road);
    let road_raw = decode(GraphTopic::Road)?;
    let state_raw = decode(GraphTopic::State)?;
    let command_raw = decode(GraphTopic::Command)?;
    let damper_raw = decode(GraphTopic::Damper)?;
    fn all<T: serde::de::DeserializeOwned>(
        raw: &Option<Vec<Vec<u8>>>,
        topic: &str,
        type_name: &str,
    ) -> Result<Vec<T>, BagError> {
        raw.iter()
            .flatten()
            .enumerate()
            .map(|(i, d)| {
                cdr::decode(d).map_err(|e| BagError::Decode {
                    topic: topic.to_string(),
                    index: i,
                    type_name: type_name.to_string(),
                    message: e.to_string(),
                })
            })
            .collect()
    }
    let roads: Vec<msg::RoadProfile> = all(
        &road_raw,
        &full(GraphTopic::Road),
        &GraphTopic::Road.type_name(),
    )?;
    let states: Vec<msg::CarState> = all(
        &state_raw,
        &full(GraphTopic::State),
        &GraphTopic::State.type_name(),
    )?;
    let commands: Vec<msg::DamperCommand> = all(
        &command_raw,
        &full(GraphTopic::Command),
        &GraphTopic::Command.type_name(),
    )?;
    // A bag of a writer from before DamperState gained `command_step` and `command_stamp`
    // (appended at its end, 16 bytes of CDR) is read with them zero: nothing but the
    // real-time latency reads them.
    let mut legacy_dampers = 0usize;
    let damper_raw = damper_raw.map(|raw| {
        raw.into_iter()
            .map(|d| {
                let (d, legacy) = complete_damper_state(d);
                legacy_dampers += usize::from(legacy);
                d
            })
            .collect::<Vec<_>>()
    });
    if legacy_dampers > 0 {
        notes.push(format!(
            "{legacy_dampers} messages of {} lack command_step and command_stamp (an older DamperState): read with them zero",
            full(GraphTopic::Damper)
        ));
    }
    let dampers: Vec<msg::DamperState> = all(
        &damper_raw,
        &full(GraphTopic::Damper),
        &GraphTopic::Damper.type_name(),
    )?;
    for (t, n) in [
        (GraphTopic::Road, roads.len()),
        (GraphTopic::State, states.len()),
        (GraphTopic::Command, commands.len()),
        (GraphTopic::Damper, dampers.len()),
    ] {
        if n == 0 {
            notes.push(format!("no {} in the bag", full(t)));
        }
    }
    if states.is_empty() && dampers.is_empty() {
        return Err(TraceError::NoGraphTopics {
            path: path.to_path_buf(),
            found: channels
                .iter()
                .map(|(t, ty)| format!("{t} ({ty})"))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    // The period: the recorder's, or from stamps against steps.
    let period_s = match bag
        .custom("control_period_s")
        .and_then(|t| t.parse::<f64>().ok())
    {
        Some(h) if h > 0.0 => {
            notes.push(format!("period {h} s from the recorder's metadata"));
            h
        }
        _ => {
            let stamped: Vec<(u64, i64)> = if states.len() >= 2 {
                states
                    .iter()
                    .map(|m| (m.step, m.header.stamp.as_nanos()))
                    .collect()
            } else {
                dampers
                    .iter()
                    .map(|m| (m.step, m.header.stamp.as_nanos()))
                    .collect()
            };
            let mut ratios: Vec<f64> = stamped
                .windows(2)
                .filter(|w| w[1].0 > w[0].0)
                .map(|w| (w[1].1 - w[0].1) as f64 * 1e-9 / (w[1].0 - w[0].0) as f64)
                .filter(|r| *r > 0.0)
                .collect();
            if ratios.is_empty() {
                return Err(TraceError::Period {
                    path: path.to_path_buf(),
                    message: "the period cannot be found: no metadata, and no two messages with increasing steps and stamps".into(),
                });
            }
            ratios.sort_by(f64::total_cmp);
            let h = ratios[ratios.len() / 2];
            // Round to the nearest nanosecond-exact period the stamps can express.
            let h = (h * 1e9).round() * 1e-9;
            notes.push(format!(
                "period {h} s from the stamps and steps (no recorder metadata)"
            ));
            h
        }
    };
    let field = |e: dbw_msgs::convert::WireError| TraceError::Field {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut by_step: BTreeMap<u64, TraceStep> = BTreeMap::new();
    let mut repeats = [0usize; 4];
    for m in &roads {
        let s = entry(&mut by_step, m.step, period_s);
        repeats[0] += usize::from(s.road.is_some());
        s.road = Some(road_from_wire(m, period_s).map_err(field)?);
    }
    for m in &states {
        let s = entry(&mut by_step, m.step, period_s);
        repeats[1] += usize::from(s.state.is_some());
        s.state = Some(state_from_wire(m, period_s).map_err(field)?);
    }
    for m in &commands {
        let s = entry(&mut by_step, m.step, period_s);
        repeats[2] += usize::from(s.command.is_some());
        s.command = Some(command_from_wire(m, period_s).map_err(field)?);
    }
    let realtime = bag.custom("mode") == Some("realtime");
    if realtime {
        // The plant's pairing: by arrival, not by the steps the messages carry (timers
        // repeat and skip them). Over its step k the plant applies the latest damper state
        // and road sample that reached it before it published car state k.
        let mut by_stamp: Vec<(u64, i64)> = states
            .iter()
            .map(|m| (m.step, m.header.stamp.as_nanos()))
            .collect();
        by_stamp.sort();
        let latest_before = |times: &[u64]| -> Vec<(u64, Option<usize>)> {
            let mut order: Vec<usize> = (0..times.len()).collect();
            order.sort_by_key(|&i| times[i]);
            let mut next = 0;
            let mut latest = None;
            by_stamp
                .iter()
                .map(|&(k, stamp)| {
                    while next < order.len() && (times[order[next]] as i64) <= stamp {
                        latest = Some(order[next]);
                        next += 1;
                    }
                    (k, latest)
                })
                .collect()
        };
        // The plant's block: what it applied. The damper's: each record with the stroke it
        // was computed from (its own step), as in lockstep.
        for (k, i) in latest_before(&damper_arrivals) {
            if let Some(i) = i {
                let mut d = damper_from_wire(&dampers[i], period_s).map_err(field)?;
                d.step = k;
                d.time_s = k as f64 * period_s;
                entry(&mut by_step, k, period_s).applied = Some(d);
            }
        }
        for m in &dampers {
            let s = entry(&mut by_step, m.step, period_s);
            repeats[3] += usize::from(s.damper.is_some());
            s.damper = Some(damper_from_wire(m, period_s).map_err(field)?);
        }
        // The road the plant used replaces the road samples paired by step.
        for s in by_step.values_mut() {
            s.road = None;
        }
        for (k, i) in latest_before(&road_arrivals) {
            if let Some(i) = i {
                let mut r = road_from_wire(&roads[i], period_s).map_err(field)?;
                r.step = k;
                r.time_s = k as f64 * period_s;
                entry(&mut by_step, k, period_s).road = Some(r);
            }
        }
        notes.push("real-time run: each step's road sample and applied damper force are the latest that reached the plant before its car state of that step (what it applied over the step); each damper record stays with the stroke it was computed from and each command with the car state it answered".into());
    } else {
        for m in &dampers {
            let s = entry(&mut by_step, m.step, period_s);
            repeats[3] += usize::from(s.damper.is_some());
            s.damper = Some(damper_from_wire(m, period_s).map_err(field)?);
        }
    }
    for (t, r) in data_topics.iter().zip(repeats) {
        if r > 0 {
            notes.push(format!(
                "{r} messages of {} repeat a step already seen; the last of each step is kept",
                full(*t)
            ));
        }
    }
    let (Some(&first), Some(&last)) = (by_step.keys().next(), by_step.keys().next_back()) else {
        return Err(TraceError::NoGraphTopics {
            path: path.to_path_buf(),
            found: "no message".into(),
        });
    };
    let mut steps = Vec::with_capacity((last - first + 1) as usize);
    let mut gaps = 0usize;
    for k in first..=last {
        match by_step.remove(&k) {
            Some(s) => steps.push(s),
            None => {
                gaps += 1;
                steps.push(TraceStep {
                    step: k,
                    time_s: k as f64 * period_s,
                    road: None,
                    state: None,
                    command: None,
                    damper: None,
                    applied: None,
                });
            }
        }
    }
    if gaps > 0 {
        notes.push(format!(
            "{gaps} steps between {first} and {last} have no message at all"
        ));
    }
    Ok(TraceRead {
        trace: Trace {
            period_s,
            steps,
            source: path.display().to_string(),
        },
        namespace: ns,
        mode: bag.custom("mode").map(str::to_string),
        notes,
    })
}

/// The CDR of a `DamperState`, completed with `command_step` and `command_stamp` zero when it
/// comes from a writer older than those two fields (which were appended at the message's
/// end: 16 bytes of CDR, aligned, so zeros in either byte order); true then. Anything else
/// is returned as it is, for the decoder to judge.
fn complete_damper_state(bytes: Vec<u8>) -> (Vec<u8>, bool) {
    if cdr::decode::<msg::DamperState>(&bytes).is_ok() {
        return (bytes, false);
    }
    let mut padded = bytes.clone();
    padded.extend_from_slice(&[0u8; 16]);
    // Exactly the two fields short: the completed message re-encodes to its own length.
    let whole = cdr::decode::<msg::DamperState>(&padded)
        .ok()
        .and_then(|m| cdr::encode(&m).ok())
        .is_some_and(|e| e.len() == padded.len());
    if whole {
        (padded, true)
    } else {
        (bytes, false)
    }
}

fn entry(by_step: &mut BTreeMap<u64, TraceStep>, k: u64, period_s: f64) -> &mut TraceStep {
    by_step.entry(k).or_insert_with(|| TraceStep {
        step: k,
        time_s: k as f64 * period_s,
        road: None,
        state: None,
        command: None,
        damper: None,
        applied: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: a bag written before `DamperState` gained `command_step` and
    /// `command_stamp` must still be read (other writers' bags are judged), with them zero.
    #[test]
    fn an_older_damper_state_without_its_command_fields_is_read_with_them_zero() {
        let m = msg::DamperState {
            step: 7,
            kind: msg::DamperState::KIND_MRD,
            force_n: 812.5,
            current_a: 1.25,
            drive_power_w: 3.0,
            ..Default::default()
        };
        let full = cdr::encode(&m).expect("encodes");
        let old = full[..full.len() - 16].to_vec();
        assert!(cdr::decode::<msg::DamperState>(&old).is_err());
        let (completed, legacy) = complete_damper_state(old);
        assert!(legacy);
        assert_eq!(
            cdr::decode::<msg::DamperState>(&completed).expect("decodes"),
            m
        );
        // A current message is left alone, and so is one that is broken some other way.
        let (same, legacy) = complete_damper_state(full.clone());
        assert!(!legacy);
        assert_eq!(same, full);
        let broken = full[..full.len() - 3].to_vec();
        assert_eq!(complete_damper_state(broken.clone()), (broken, false));
    }
}
