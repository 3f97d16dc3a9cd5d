//! What every node shares: the ROS command line, the parameters (files, overrides, the
//! parameter services with validation), the DDS participant, topics with their QoS, rosout
//! logging, and the graph's runtime settings.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use dbw_msgs::RosMessage;
use dbw_physics::params::{
    GRAPH_PREFIX, ParamError, ParamSet, SHARED_KEYS, SimulationParams, Validate,
};
use dbw_physics::runner::{extract_own, extract_shared};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, Subscription,
    log::LogLevel,
    qos::{Durability, History, WhenFull},
};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_norway::Value;

use crate::args::{RosArgs, resolve_topic};
use crate::context::{DiscoveryRange, make_context};

/// How the graph keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// One exchange step at a time on sim time, as fast as the middleware allows.
    Lockstep,
    /// Wall-clock timers at each node's rate.
    Realtime,
}

/// The graph's runtime settings: the `graph.` keys of the `/**` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphParams {
    /// `lockstep` or `realtime`.
    pub mode: Mode,
    /// How long a node waits at start for the readers and writers it needs [s].
    pub start_timeout_s: f64,
    /// In lockstep, how long a node waits for one input before it gives up [s] (for step
    /// 0, see [`GraphParams::input_timeout_s`]).
    pub step_timeout_s: f64,
    /// After its last step a node stays up, so that late readers get its last messages,
    /// until SIGTERM or this long [s].
    pub linger_s: f64,
    /// Readers beyond the graph's own (probes, a recorder) that every publisher waits for
    /// before its first message, so that they miss nothing.
    pub observers: u32,
    /// Readers of `/clock` the plant waits for before step 0: the nodes that pace on it
    /// (the road generator, a player). Best effort cannot repair what a reader that
    /// matched late missed, and a node that never hears the clock stalls the graph.
    pub clock_readers: u32,
    /// Readers of `car_state` the plant (or a player standing in for it) waits for before
    /// step 0: the controller; none when recorded commands stand in for it. (The damper
    /// reads `damper_stroke`, of which one reader is waited for.) The launcher sets it from
    /// the graph it starts.
    pub state_readers: u32,
    /// How many samples the road generator may publish ahead of the plant.
    pub road_lead_steps: u32,
    /// The largest damper force the plant accepts, as a multiple of what the damper can
    /// give at the stroke velocity [-]: its force at its largest input (2 A, the supply
    /// pressure) at the plant's suspension velocity, or at 1 m/s if slower. A force beyond
    /// it stops the plant with the step, the value and the bound.
    pub damper_force_bound_multiple: f64,
    /// Lockstep: the plant publishes `/clock` at every this many steps (t_k for k a
    /// multiple of it) [steps]. 1: every step. The road paces on it, so it must not exceed
    /// `road_lead_steps`; a larger period spares the graph a message per step.
    #[serde(default = "one")]
    pub clock_period_steps: u32,
    /// Lockstep: how many steps in the middle of the run each node stamps for the step
    /// breakdown (`RESULT_DIR/NODE.trace.csv`, [`crate::step_trace`]); 0: none.
    #[serde(default)]
    pub trace_steps: u32,
    /// Where the plant writes `indices.json` (and in real time `latency.json`) at the end
    /// of a run (empty: nowhere).
    pub result_dir: String,
}

fn one() -> u32 {
    1
}

impl GraphParams {
    /// The readers a publisher waits for: the graph's own `graph_readers` plus the
    /// observers.
    pub fn readers(&self, graph_readers: usize) -> usize {
        graph_readers + self.observers as usize
    }

    /// How long a node waits for step `k`'s input in lockstep [s]: `start_timeout_s` for
    /// step 0, which ends the graph's start (a node may still be discovering a peer that
    /// already discovered it: one-sided matches were seen to take over 10 s while other
    /// participants started), `step_timeout_s` after it.
    pub fn input_timeout_s(&self, k: u64) -> f64 {
        if k == 0 {
            self.start_timeout_s.max(self.step_timeout_s)
        } else {
            self.step_timeout_s
        }
    }
}

impl Validate for GraphParams {
    fn validate(&self, c: &mut dbw_physics::params::Check) {
        c.positive("start_timeout_s", self.start_timeout_s);
        c.positive("step_timeout_s", self.step_timeout_s);
        c.non_negative("linger_s", self.linger_s);
        c.count_within("observers", self.observers.into(), 0, 64);
        c.count_within("clock_readers", self.clock_readers.into(), 0, 64);
        c.count_within("state_readers", self.state_readers.into(), 0, 64);
        c.count_within("road_lead_steps", self.road_lead_steps.into(), 1, 100_000);
        c.that(
            "clock_period_steps",
            self.clock_period_steps >= 1 && self.clock_period_steps <= self.road_lead_steps,
            self.clock_period_steps,
            "a period of 1 up to graph.road_lead_steps steps (the road paces on /clock)",
        );
        c.within(
            "damper_force_bound_multiple",
            self.damper_force_bound_multiple,
            1.0,
            1e3,
        );
    }
}

/// The parameter set of the node `name` from the command line `ros`: the files in order,
/// then the overrides that apply to it. As in ROS 2, `-p key:=value` applies to the node
/// the command line starts (`started`: `name` is that node) and `-p NODE:key:=value` only
/// to the node called NODE.
pub fn node_param_set(
    name: &str,
    namespace: &str,
    ros: &RosArgs,
    started: bool,
) -> Result<ParamSet, ParamError> {
    let mut set = ParamSet::with_namespace(name, namespace);
    for file in &ros.params_files {
        set.add_file(file)?;
    }
    for o in &ros.overrides {
        match qualified_override(o) {
            Some((node, rest)) if node == name => set.apply_override(rest)?,
            Some(_) => {}
            None if started => set.apply_override(o)?,
            None => {}
        }
    }
    Ok(set)
}

/// `NODE:key:=value` as (NODE, `key:=value`); `None` for an override of no node.
fn qualified_override(text: &str) -> Option<(&str, &str)> {
    let (key, _) = text.split_once(":=")?;
    let (node, _) = key.split_once(':')?;
    Some((node, &text[node.len() + 1..]))
}

/// Everything one node's parameters hold, typed.
#[derive(Debug, Clone)]
pub struct Config<T> {
    /// The node's own parameters.
    pub own: T,
    /// The shared ones (`/**`).
    pub shared: SimulationParams,
    /// The graph runtime's (`/**` under `graph.`).
    pub graph: GraphParams,
}

/// Extracts and checks every part of a node's parameter set.
pub fn extract_config<T: DeserializeOwned + Validate>(
    set: &ParamSet,
) -> Result<Config<T>, ParamError> {
    Ok(Config {
        own: extract_own(set)?,
        shared: extract_shared(set)?,
        graph: set.only_prefix(GRAPH_PREFIX).extract()?,
    })
}

/// Every parameter of a node as (dotted key, value), from its typed parameters.
pub fn declared_values<T: Serialize>(config: &Config<T>) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    for (prefix, value) in [
        ("", serde_norway::to_value(&config.own)),
        ("", serde_norway::to_value(&config.shared)),
        ("graph", serde_norway::to_value(&config.graph)),
    ] {
        if let Ok(value) = value {
            flatten_value(prefix, value, &mut out);
        }
    }
    out
}

fn flatten_value(prefix: &str, value: Value, out: &mut Vec<(String, Value)>) {
    match value {
        Value::Mapping(map) => {
            for (k, v) in map {
                if let Value::String(k) = k {
                    let key = if prefix.is_empty() {
                        k
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten_value(&key, v, out);
                }
            }
        }
        leaf => out.push((prefix.to_string(), leaf)),
    }
}

/// Sets `flag` at the first SIGINT or SIGTERM.
fn watch_signals(flag: Arc<AtomicBool>) -> Result<(), NodeError> {
    use tokio::signal::unix::{SignalKind, signal};
    let install = |kind| {
        signal(kind).map_err(|e| NodeError::Create {
            what: "a signal handler".into(),
            message: e.to_string(),
        })
    };
    let mut interrupt = install(SignalKind::interrupt())?;
    let mut terminate = install(SignalKind::terminate())?;
    tokio::spawn(async move {
        tokio::select! {
            _ = interrupt.recv() => {}
            _ = terminate.recv() => {}
        }
        flag.store(true, Ordering::SeqCst);
    });
    Ok(())
}

/// Publishes this process's node information on `ros_discovery_info` again every second.
///
/// ROS 2 tools learn node names from that topic (rmw_dds_common's graph cache), and
/// ros2-client publishes it only when the process's entities change. Its writer is
/// transient-local, but a Fast DDS reader that matched after the last change was seen to
/// go without it for tens of seconds: `ros2 node list` missed our nodes, and rclpy's
/// parameter clients never found their services. Repeating the same (idempotent) message
/// closes the gap within a second.
fn announce_periodically(context: &Context) -> Result<(), NodeError> {
    use ros2_client::builtin_topics::ros_discovery;
    let create = |what: &str, e: &dyn std::fmt::Debug| NodeError::Create {
        what: what.to_string(),
        message: format!("{e:?}"),
    };
    let participant = context.domain_participant();
    let topic = participant
        .create_topic(
            ros_discovery::TOPIC_NAME.to_string(),
            ros_discovery::TYPE_NAME.to_string(),
            &ros_discovery::QOS_PUB,
            rustdds::TopicKind::NoKey,
        )
        .map_err(|e| create("the ros_discovery_info topic", &e))?;
    let publisher = participant
        .create_publisher(&ros_discovery::QOS_PUB)
        .map_err(|e| create("a ros_discovery_info publisher", &e))?;
    let writer = publisher
        .create_datawriter_no_key_cdr::<ros2_client::entities_info::ParticipantEntitiesInfo>(
            &topic, None,
        )
        .map_err(|e| create("a ros_discovery_info writer", &e))?;
    let context = context.clone();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        loop {
            tick.tick().await;
            if let Err(e) = writer.write(context.participant_entities_info(), None) {
                eprintln!("cannot announce the node on ros_discovery_info: {e:?}");
            }
        }
    });
    Ok(())
}

/// Why a node stopped.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The command line.
    #[error(transparent)]
    Args(#[from] crate::args::ArgsError),
    /// The parameters.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The DDS participant.
    #[error(transparent)]
    Context(#[from] crate::context::ContextError),
    /// ros2-client refused to make a node, topic, publisher or subscription.
    #[error("cannot create {what}: {message}")]
    Create {
        /// What.
        what: String,
        /// Why.
        message: String,
    },
    /// The graph did not come together in time.
    #[error("{0}")]
    NotMatched(String),
    /// SIGINT or SIGTERM arrived while the node was waiting to start.
    #[error("stopped by a signal while waiting for the graph")]
    Interrupted,
    /// SIGINT or SIGTERM arrived in the middle of a lockstep run: the run is incomplete,
    /// and the node exits non-zero so that a launcher knows it was stopped from outside.
    #[error("stopped by a signal at step {step} of {steps}: the run is incomplete")]
    StoppedMidRun {
        /// The step the node was at.
        step: u64,
        /// The steps of the run.
        steps: u64,
    },
    /// An input of the lockstep protocol is late, missing or out of order.
    #[error("lockstep protocol: {0}")]
    Protocol(String),
    /// A message could not be converted.
    #[error(transparent)]
    Wire(#[from] dbw_msgs::convert::WireError),
    /// Publishing failed.
    #[error("cannot publish on {topic}: {message}")]
    Publish {
        /// The topic.
        topic: String,
        /// Why.
        message: String,
    },
    /// Reading failed.
    #[error("cannot read {topic}: {message}")]
    Read {
        /// The topic.
        topic: String,
        /// Why.
        message: String,
    },
    /// Writing a result file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

/// Which keys may change while a node runs: those whose new value the node applies at
/// its next step. All others are fixed for the run.
pub type LiveKey = fn(&str) -> bool;

/// One node's ROS side, made from its command line.
pub struct NodeRuntime {
    node: Node,
    name: String,
    namespace: String,
    /// The command line the node was started with (its files, overrides and remaps).
    args: RosArgs,
    params: Arc<Mutex<ParamSet>>,
    changed: Arc<AtomicBool>,
    signalled: Arc<AtomicBool>,
    /// The domain the node is on.
    pub domain: u16,
    /// The discovery range in use.
    pub range: DiscoveryRange,
    /// Where long waits are reported (set once the graph parameters are known).
    stall: std::sync::OnceLock<crate::lockstep::StallReport>,
    // Keep the context alive as long as the node.
    _context: Context,
}

impl NodeRuntime {
    /// Parses `args` (after the program name), loads the parameters of the node
    /// `default_name` (or its `__node` remap), checks them with `check`, and starts the
    /// node with its parameter services on a DDS participant of the environment's domain.
    /// `live` says which keys may be set while it runs.
    pub fn start<T: DeserializeOwned + Serialize + Validate + 'static>(
        default_name: &str,
        args: Vec<String>,
        live: LiveKey,
    ) -> Result<(NodeRuntime, Config<T>), NodeError> {
        let ros = RosArgs::parse(args)?;
        let name = ros
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        let namespace = ros.namespace.clone().unwrap_or_else(|| "/".to_string());
        let set = node_param_set(&name, &namespace, &ros, true)?;
        let config: Config<T> = extract_config(&set)?;
        // SIGINT and SIGTERM are watched from the start, so that a node still waiting for
        // the graph stops at once (the step loops listen for them themselves too: every
        // tokio signal listener is told).
        let signalled = Arc::new(AtomicBool::new(false));
        watch_signals(Arc::clone(&signalled))?;
        let (context, domain, range) = make_context()?;
        let params = Arc::new(Mutex::new(set.clone()));
        let changed = Arc::new(AtomicBool::new(false));
        let mut options = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(true);
        // Declared from the typed values, so that every parameter has its struct's type
        // (a double given as `90` on the command line is still a double).
        for (key, value) in declared_values(&config) {
            if let Some(value) = to_parameter(&value) {
                options = options.declare_parameter(&key, value);
            }
        }
        // The validator also sees the declarations at node creation: the run-time rules
        // apply only once the node is up.
        let running = Arc::new(AtomicBool::new(false));
        let validator_running = Arc::clone(&running);
        let validator_set = Arc::clone(&params);
        options = options.parameter_validator(Box::new(move |key, value| {
            if key == "use_sim_time" || !validator_running.load(Ordering::SeqCst) {
                return Ok(());
            }
            if !live(key) {
                return Err(format!("`{key}` is fixed while the node runs"));
            }
            let yaml = from_parameter(value)
                .ok_or_else(|| format!("`{key}`: unsupported parameter type"))?;
            let mut candidate = validator_set
                .lock()
                .map_err(|_| "parameter store poisoned".to_string())?
                .clone();
            candidate.set(key, yaml, dbw_physics::params::Origin::Runtime);
            extract_config::<T>(&candidate)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }));
        let action_set = Arc::clone(&params);
        let action_flag = Arc::clone(&changed);
        let action_running = Arc::clone(&running);
        options = options.parameter_set_action(Box::new(move |key, value| {
            if key == "use_sim_time" || !action_running.load(Ordering::SeqCst) {
                return Ok(());
            }
            if let (Some(yaml), Ok(mut set)) = (from_parameter(value), action_set.lock()) {
                set.set(key, yaml, dbw_physics::params::Origin::Runtime);
                action_flag.store(true, Ordering::SeqCst);
            }
            Ok(())
        }));
        let full = if namespace == "/" {
            format!("/{name}")
        } else {
            format!("{namespace}/{name}")
        };
        let node_name = NodeName::new(&namespace, &name).map_err(|e| NodeError::Create {
            what: format!("node {full}"),
            message: format!("{e:?}"),
        })?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| NodeError::Create {
                what: format!("node {full}"),
                message: format!("{e:?}"),
            })?;
        if config.graph.mode == Mode::Lockstep {
            // Stamps are sim time in lockstep; tell ROS tools so.
            let _ = node.set_parameter("use_sim_time", ParameterValue::Boolean(true));
        }
        running.store(true, Ordering::SeqCst);
        announce_periodically(&context)?;
        let spinner = node.spinner().map_err(|e| NodeError::Create {
            what: "the node's spinner".into(),
            message: format!("{e:?}"),
        })?;
        tokio::spawn(async move {
            if let Err(e) = spinner.spin().await {
                eprintln!("spinner stopped: {e:?}");
            }
        });
        Ok((
            NodeRuntime {
                node,
                name,
                namespace,
                args: ros,
                params,
                changed,
                signalled,
                domain,
                range,
                stall: std::sync::OnceLock::new(),
                _context: context,
            },
            config,
        ))
    }

    /// The parameters another node of the graph is given by the same files and by the
    /// node-qualified overrides (`-p OTHER:key:=value`) of this node's command line: what
    /// a node must know of a neighbour's model (the plant: the damper's capacity, to bound
    /// the forces it accepts).
    pub fn params_of<U: DeserializeOwned + Validate>(&self, other: &str) -> Result<U, NodeError> {
        let set = node_param_set(other, &self.namespace, &self.args, false)?;
        Ok(extract_own(&set)?)
    }

    /// The ros2-client node.
    pub fn node(&self) -> &Node {
        &self.node
    }

    /// The node's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Reports long waits (for inputs, readers, writers) to `<result_dir>/<name>.waiting`
    /// from now on (see [`crate::lockstep::StallReport`]); the first call wins.
    pub fn report_stalls_in(&self, result_dir: &str) {
        let _ = self
            .stall
            .set(crate::lockstep::StallReport::new(result_dir, &self.name));
    }

    /// Where long waits are reported (nowhere before [`Self::report_stalls_in`]).
    pub fn stall(&self) -> crate::lockstep::StallReport {
        self.stall
            .get()
            .cloned()
            .unwrap_or_else(|| crate::lockstep::StallReport::new("", &self.name))
    }

    /// The node's namespace.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The fully resolved name of topic `name`.
    pub fn topic_name(&self, name: &str) -> String {
        resolve_topic(name, &self.namespace, &self.args.remaps)
    }

    fn topic<M: RosMessage>(
        &self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<(rustdds::Topic, String), NodeError> {
        let resolved = self.topic_name(name);
        let ros_name = Name::parse(&resolved).map_err(|e| NodeError::Create {
            what: format!("topic name {resolved}"),
            message: format!("{e:?}"),
        })?;
        let topic = self
            .node
            .create_topic(&ros_name, MessageTypeName::new(M::PACKAGE, M::NAME), qos)
            .map_err(|e| NodeError::Create {
                what: format!("topic {resolved}"),
                message: format!("{e:?}"),
            })?;
        Ok((topic, resolved))
    }

    /// A publisher on topic `name` (resolved in the namespace, remapped).
    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<Out<M>, NodeError> {
        let (topic, resolved) = self.topic::<M>(name, qos)?;
        let publisher =
            self.node
                .create_publisher(&topic, None)
                .map_err(|e| NodeError::Create {
                    what: format!("publisher on {resolved}"),
                    message: format!("{e:?}"),
                })?;
        Ok(Out {
            publisher,
            topic: resolved,
        })
    }

    /// A subscription on topic `name` (resolved in the namespace, remapped).
    pub fn subscription<M: RosMessage + DeserializeOwned + 'static>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<In<M>, NodeError> {
        let (topic, resolved) = self.topic::<M>(name, qos)?;
        let subscription =
            self.node
                .create_subscription(&topic, None)
                .map_err(|e| NodeError::Create {
                    what: format!("subscription to {resolved}"),
                    message: format!("{e:?}"),
                })?;
        Ok(In {
            subscription,
            topic: resolved,
        })
    }

    /// Logs to rosout (with the node's name) and to stderr.
    pub fn log(&self, level: LogLevel, message: &str) {
        ros2_client::rosout!(self.node, level, "{}", message);
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        eprintln!("[{tag}] [{}]: {message}", self.fully_qualified_name());
    }

    /// `/ns/name`.
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }

    /// If a parameter was set since the last call, the node's current parameters.
    pub fn take_changed<T: DeserializeOwned + Validate>(&self) -> Option<Config<T>> {
        if !self.changed.swap(false, Ordering::SeqCst) {
            return None;
        }
        let set = self.params.lock().ok()?.clone();
        extract_config(&set).ok()
    }

    /// Waits until `out` has at least `n` matched readers.
    pub async fn wait_for_readers<M: Serialize>(
        &self,
        out: &Out<M>,
        n: usize,
        timeout_s: f64,
    ) -> Result<(), NodeError> {
        self.wait_until(
            timeout_s,
            &format!("{n} matched readers of {}", out.topic),
            || out.publisher.get_subscription_count(&self.node) >= n,
            || {
                format!(
                    "{} has {} matched readers after {timeout_s} s; it needs {n}",
                    out.topic,
                    out.publisher.get_subscription_count(&self.node)
                )
            },
        )
        .await
    }

    /// Waits until `input` has at least `n` matched writers.
    pub async fn wait_for_writers<M: 'static>(
        &self,
        input: &In<M>,
        n: usize,
        timeout_s: f64,
    ) -> Result<(), NodeError> {
        self.wait_until(
            timeout_s,
            &format!("{n} matched writers of {}", input.topic),
            || input.subscription.get_publisher_count(&self.node) >= n,
            || {
                format!(
                    "{} has {} matched writers after {timeout_s} s; it needs {n}",
                    input.topic,
                    input.subscription.get_publisher_count(&self.node)
                )
            },
        )
        .await
    }

    async fn wait_until(
        &self,
        timeout_s: f64,
        what: &str,
        ready: impl Fn() -> bool,
        why: impl Fn() -> String,
    ) -> Result<(), NodeError> {
        let started = tokio::time::Instant::now();
        let deadline = started + Duration::from_secs_f64(timeout_s);
        let report_at = started + Duration::from_secs_f64(crate::lockstep::STALL_REPORT_S);
        let stall = self.stall();
        let mut report = stall.guard();
        loop {
            if ready() {
                return Ok(());
            }
            if self.signalled.load(Ordering::SeqCst) {
                return Err(NodeError::Interrupted);
            }
            let now = tokio::time::Instant::now();
            if now >= deadline {
                return Err(NodeError::NotMatched(why()));
            }
            if now >= report_at {
                report.waiting(what);
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
}

/// A publisher and its resolved topic name.
pub struct Out<M: Serialize> {
    publisher: Publisher<M>,
    /// The resolved topic name.
    pub topic: String,
}

impl<M: Serialize> Out<M> {
    /// Publishes one message.
    pub fn publish(&self, message: M) -> Result<(), NodeError> {
        use ros2_client::WriteError as W;
        self.publisher
            .publish(message)
            .map_err(|e| NodeError::Publish {
                topic: self.topic.clone(),
                message: match e {
                    W::Serialization { reason, .. } => format!("serialisation: {reason}"),
                    W::Poisoned { reason, .. } => format!("poisoned: {reason}"),
                    W::Io(e) => format!("I/O: {e}"),
                    W::WouldBlock { .. } => "the send window stayed full".into(),
                    W::Internal { reason } => format!("internal: {reason}"),
                    W::Middleware { reason, .. } => format!("middleware: {reason}"),
                },
            })
    }
}

/// A subscription and its resolved topic name.
pub struct In<M: 'static> {
    subscription: Subscription<M>,
    /// The resolved topic name.
    pub topic: String,
}

impl<M: DeserializeOwned + 'static> In<M> {
    /// The next message, waiting for it.
    pub async fn next(&self) -> Result<M, NodeError> {
        self.subscription
            .async_take()
            .await
            .map(|(m, _)| m)
            .map_err(|e| NodeError::Read {
                topic: self.topic.clone(),
                message: format!("{e:?}"),
            })
    }

    /// A message if one is waiting.
    pub fn try_next(&self) -> Result<Option<M>, NodeError> {
        self.subscription
            .take()
            .map(|o| o.map(|(m, _)| m))
            .map_err(|e| NodeError::Read {
                topic: self.topic.clone(),
                message: format!("{e:?}"),
            })
    }
}

pub use dbw_msgs::topics::{CLOCK_WRITER_DEPTH, DATA_DEPTH};

/// The QoS of the graph's data topics: reliable with a deep history (see [`DATA_DEPTH`]),
/// volatile, so that any reader matches (rclpy's defaults included).
pub fn data_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Block)
        .history(History::KeepLast { depth: DATA_DEPTH })
        .durability(Durability::Volatile)
}

/// The QoS a node reads its loop inputs with. Lockstep: [`data_qos`], every step's message
/// waited for. Real time: latest-value semantics, as ROS's sensor-data profile (best
/// effort, keep last 5, volatile): a reader that falls behind under load takes the newest
/// sample instead of waiting for the repair of an old one (a soak with reliable KEEP_LAST
/// 10000 saw 1.7-3.6 s of lag). The writers stay reliable with a deep history, so the
/// recorder, which reads with [`data_qos`], still keeps every message.
pub fn loop_qos(mode: Mode) -> QosProfile {
    match mode {
        Mode::Lockstep => data_qos(),
        Mode::Realtime => QosProfile::subscription_default()
            .reliability_best_effort()
            .history(History::KeepLast { depth: 5 })
            .durability(Durability::Volatile),
    }
}

/// The QoS of `/clock`: best effort, keep last 1, volatile, as ROS's own clock QoS. Sim
/// time is a "latest value" signal: a reader that stalls (a paused `ros2 topic echo`) must
/// not hold the plant back, and RustDDS would block a reliable writer after 8192
/// unacknowledged samples whatever its history depth. Readers of `/clock` must ask for
/// best effort (ROS tools do); nothing in the step protocol depends on every sample.
pub fn clock_qos() -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth: 1 })
        .durability(Durability::Volatile)
}

/// The QoS `/clock` is published with: [`clock_qos`], but keeping the last
/// [`CLOCK_WRITER_DEPTH`] samples so that none is dropped before it is sent. Still best
/// effort: a stalled reader cannot hold the plant back.
pub fn clock_writer_qos() -> QosProfile {
    clock_qos().history(History::KeepLast {
        depth: CLOCK_WRITER_DEPTH as usize,
    })
}

/// A YAML parameter value as a ROS parameter value (None for mappings and nulls).
pub fn to_parameter(v: &Value) -> Option<ParameterValue> {
    Some(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                ParameterValue::Integer(i)
            } else if let Some(u) = n.as_u64() {
                ParameterValue::Integer(i64::try_from(u).ok()?)
            } else {
                ParameterValue::Double(n.as_f64()?)
            }
        }
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.iter().all(|i| i.is_bool()) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(|i| i.as_i64().is_some()) {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(|i| i.as_f64().is_some()) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(|i| i.is_string()) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|i| i.as_str().map(String::from))
                        .collect(),
                )
            } else {
                return None;
            }
        }
        _ => return None,
    })
}

/// A ROS parameter value as a YAML value.
pub fn from_parameter(v: &ParameterValue) -> Option<Value> {
    Some(match v {
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::Number((*i).into()),
        ParameterValue::Double(d) => Value::Number((*d).into()),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::BooleanArray(a) => {
            Value::Sequence(a.iter().map(|b| Value::Bool(*b)).collect())
        }
        ParameterValue::IntegerArray(a) => {
            Value::Sequence(a.iter().map(|i| Value::Number((*i).into())).collect())
        }
        ParameterValue::DoubleArray(a) => {
            Value::Sequence(a.iter().map(|d| Value::Number((*d).into())).collect())
        }
        ParameterValue::StringArray(a) => {
            Value::Sequence(a.iter().map(|s| Value::String(s.clone())).collect())
        }
        ParameterValue::NotSet | ParameterValue::ByteArray(_) => return None,
    })
}

/// Keys that are shared by all nodes or belong to the graph: never live.
pub fn is_run_constant(key: &str) -> bool {
    SHARED_KEYS.contains(&key) || key.starts_with(GRAPH_PREFIX)
}

/// The environment variable through which `launch-scripts/sim.sh` gives its pid.
pub const LAUNCHER_PID_ENV: &str = "DBW_LAUNCHER_PID";

/// When started by the launcher (its pid in [`LAUNCHER_PID_ENV`]), asks the kernel for a
/// SIGTERM when the launcher dies, so that a launcher killed by SIGKILL (which it cannot
/// trap) leaves no node behind; the node then stops as on any SIGTERM. Fails if the
/// launcher is already gone.
fn follow_the_launcher() -> anyhow::Result<()> {
    let Ok(text) = std::env::var(LAUNCHER_PID_ENV) else {
        return Ok(());
    };
    let launcher: libc::pid_t = text
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("{LAUNCHER_PID_ENV}={text:?} is not a process id"))?;
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes a signal number and changes only this process's
    // own death-signal setting; getppid cannot fail.
    let (rc, parent) = unsafe {
        (
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong),
            libc::getppid(),
        )
    };
    if rc != 0 {
        anyhow::bail!(
            "cannot ask for a signal on the launcher's death: {}",
            std::io::Error::last_os_error()
        );
    }
    // Checked after the request, so that a launcher dying in between is caught either way.
    if parent != launcher {
        anyhow::bail!("the launcher (pid {launcher}) is gone; not starting");
    }
    Ok(())
}

/// Runs `body` on a single-threaded tokio runtime, with one exit point: prints the error
/// and returns a failing exit code.
pub fn main_with<F, Fut>(program: &str, body: F) -> std::process::ExitCode
where
    F: FnOnce(Vec<String>) -> Fut,
    Fut: std::future::Future<Output = anyhow::Result<()>>,
{
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = follow_the_launcher() {
        eprintln!("[FATAL] [{program}]: {e}");
        return std::process::ExitCode::FAILURE;
    }
    let runtime = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{program}: cannot start the async runtime: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    match runtime.block_on(body(args)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if matches!(e.downcast_ref::<NodeError>(), Some(NodeError::Interrupted)) => {
            eprintln!("[INFO] [{program}]: stopped by a signal before step 0");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("[FATAL] [{program}]: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_qualified_override_applies_to_that_node_only() {
        assert_eq!(
            qualified_override("damper:damper_type:=fd"),
            Some(("damper", "damper_type:=fd"))
        );
        assert_eq!(qualified_override("graph.mode:=lockstep"), None);
        // A colon in the value is not a qualifier.
        assert_eq!(qualified_override("profile:=a:b"), None);
        let ros = RosArgs {
            overrides: vec![
                "seed:=3".into(),
                "damper:damper_type:=fd".into(),
                "controller:law:=passive".into(),
            ],
            ..RosArgs::default()
        };
        let started = node_param_set("damper", "/", &ros, true).unwrap();
        assert_eq!(started.get("damper_type"), Some(&Value::from("fd")));
        assert_eq!(started.get("seed"), Some(&Value::from(3)));
        assert_eq!(started.get("law"), None);
        // Another node's set, as the plant reads the damper's: its qualified overrides only.
        let neighbour = node_param_set("damper", "/", &ros, false).unwrap();
        assert_eq!(neighbour.get("damper_type"), Some(&Value::from("fd")));
        assert_eq!(neighbour.get("seed"), None);
        let plant = node_param_set("quarter_car", "/", &ros, true).unwrap();
        assert_eq!(plant.get("damper_type"), None);
        assert_eq!(plant.get("seed"), Some(&Value::from(3)));
    }

    #[test]
    fn step_zero_waits_as_long_as_the_start_and_later_steps_the_step_timeout() {
        let mut g = GraphParams {
            mode: Mode::Lockstep,
            start_timeout_s: 30.0,
            step_timeout_s: 10.0,
            linger_s: 1.0,
            observers: 0,
            clock_readers: 1,
            state_readers: 1,
            road_lead_steps: 100,
            damper_force_bound_multiple: 4.0,
            trace_steps: 0,
            clock_period_steps: 1,
            result_dir: String::new(),
        };
        assert_eq!(g.input_timeout_s(0), 30.0);
        assert_eq!(g.input_timeout_s(1), 10.0);
        assert_eq!(g.input_timeout_s(59_999), 10.0);
        // A start timeout shorter than a step's never shortens step 0.
        g.start_timeout_s = 2.0;
        assert_eq!(g.input_timeout_s(0), 10.0);
    }
}
