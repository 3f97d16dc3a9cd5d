//! `damp-by-wire bag-info` and `bag-recover`: what a recorded run holds, and the repair of
//! a recording that was killed.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use dbw_bag::Bag;
use dbw_msgs::convert::{damper_from_wire, state_from_wire};
use dbw_msgs::{CarState, DamperState};
use dbw_physics::indices::{IndexAccumulator, Indices};
use serde::Serialize;

/// Flags of `bag-info`.
#[derive(Debug, Clone, Args)]
pub struct BagInfoArgs {
    /// The bag directory.
    pub bag: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// One topic of a bag.
#[derive(Debug, Clone, Serialize)]
pub struct TopicInfo {
    /// Name.
    pub name: String,
    /// Type.
    #[serde(rename = "type")]
    pub type_name: String,
    /// Messages.
    pub count: u64,
}

/// What `bag-info` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BagInfo {
    /// The bag.
    pub bag: String,
    /// Topics.
    pub topics: Vec<TopicInfo>,
    /// All messages.
    pub message_count: u64,
    /// Time from first to last message [s].
    pub duration_s: f64,
    /// The run's parameters kept by the recorder.
    pub custom_data: BTreeMap<String, String>,
    /// The indices computed from the recorded car and damper states, as the plant does.
    pub indices: Option<Indices>,
    /// Comfort σ(ẍ1) [m/s²] (as `indices.comfort_ms2`, at the top level like simulate).
    pub comfort_ms2: Option<f64>,
    /// Road holding [mm].
    pub road_holding_mm: Option<f64>,
    /// Travel [mm].
    pub travel_mm: Option<f64>,
    /// Mean drive power [W].
    pub power_w: Option<f64>,
    /// ISO 2631-1 Wk-weighted r.m.s. of ẍ1 [m/s²].
    pub comfort_wk_ms2: Option<f64>,
    /// ISO 2631-1 vibration dose value [m/s^1.75].
    pub vdv_m_s175: Option<f64>,
}

/// The indices from a bag's `car_state` and `damper_state` topics (in its namespace),
/// paired by step, with the settling time and period the recorder kept.
pub fn bag_indices(bag: &Bag) -> Result<Option<Indices>> {
    let ns = bag.custom("namespace").unwrap_or("/");
    let topic = |name: &str| {
        if ns == "/" {
            format!("/{name}")
        } else {
            format!("{ns}/{name}")
        }
    };
    let states: Vec<CarState> = bag.decode(&topic("car_state"))?;
    let dampers: Vec<DamperState> = bag.decode(&topic("damper_state"))?;
    if states.is_empty() || dampers.is_empty() {
        return Ok(None);
    }
    let h: f64 = bag
        .custom("control_period_s")
        .context("the bag has no control_period_s in its custom_data")?
        .parse()?;
    let settle: f64 = bag
        .custom("settle_time_s")
        .context("the bag has no settle_time_s in its custom_data")?
        .parse()?;
    let mut acc = IndexAccumulator::new(settle, h);
    if bag.custom("mode") == Some("realtime") {
        // In real time a damper state answers whichever car state its command came from
        // (its stamp is that car state's), and the plant used the latest one it had. The
        // car's indices come from the car states alone, exactly as the plant summed them
        // (time = step x h); the power takes, for each car state, the latest damper state
        // answering a car state no later than it: the plant's own pairing is not in the
        // bag, so the power can differ slightly from what the launcher printed.
        let mut by_stamp: Vec<&DamperState> = dampers.iter().collect();
        by_stamp.sort_by_key(|d| d.header.stamp.as_nanos());
        let mut next = 0;
        let mut latest: Option<&DamperState> = None;
        for s in &states {
            let t = s.header.stamp.as_nanos();
            while next < by_stamp.len() && by_stamp[next].header.stamp.as_nanos() <= t {
                latest = Some(by_stamp[next]);
                next += 1;
            }
            // Through the wire checks, as the plant read them.
            let st = state_from_wire(s, h)?;
            let power = match latest {
                Some(d) => damper_from_wire(d, h)?.drive_power_w,
                None => 0.0,
            };
            acc.add_values(
                st.time_s,
                st.sprung_acceleration_m_s2,
                st.tyre_deflection_m,
                st.suspension_deflection_m,
                power,
            );
        }
        return Ok(Some(acc.indices()));
    }
    let by_step: BTreeMap<u64, &DamperState> = dampers.iter().map(|d| (d.step, d)).collect();
    for s in &states {
        let Some(d) = by_step.get(&s.step) else {
            bail!(
                "car state of step {} has no damper state in the bag",
                s.step
            );
        };
        acc.add(&state_from_wire(s, h)?, &damper_from_wire(d, h)?);
    }
    Ok(Some(acc.indices()))
}

/// `bag-info`.
pub fn info(args: &BagInfoArgs) -> Result<()> {
    let bag = Bag::open(&args.bag)?;
    let meta = &bag.metadata.rosbag2_bagfile_information;
    let indices = bag_indices(&bag)?;
    if indices.is_some_and(|ix| ix.samples == 0) {
        eprintln!(
            "damp-by-wire: warning: no recorded step comes after the settling time: the \
             indices have no samples and read 0"
        );
    }
    let out = BagInfo {
        bag: args.bag.display().to_string(),
        topics: meta
            .topics_with_message_count
            .iter()
            .map(|t| TopicInfo {
                name: t.topic_metadata.name.clone(),
                type_name: t.topic_metadata.type_name.clone(),
                count: t.message_count,
            })
            .collect(),
        message_count: meta.message_count,
        duration_s: meta.duration.nanoseconds as f64 * 1e-9,
        custom_data: meta.custom_data.clone().unwrap_or_default(),
        comfort_ms2: indices.map(|i| i.comfort_ms2),
        road_holding_mm: indices.map(|i| i.road_holding_mm),
        travel_mm: indices.map(|i| i.travel_mm),
        power_w: indices.map(|i| i.power_w),
        comfort_wk_ms2: indices.map(|i| i.comfort_wk_ms2),
        vdv_m_s175: indices.map(|i| i.vdv_m_s175),
        indices,
    };
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!("bag          {}", out.bag);
    println!(
        "storage      mcap, rosbag2 metadata version {}",
        meta.version
    );
    println!("duration     {:.3} s", out.duration_s);
    println!("messages     {}", out.message_count);
    for t in &out.topics {
        println!("  {:<24} {:<34} {:>8}", t.name, t.type_name, t.count);
    }
    for (k, v) in &out.custom_data {
        println!("  {k} = {v}");
    }
    match indices {
        Some(ix) => println!(
            "indices over {} steps after the settling time:\n  comfort      sigma(x1'')   {:>10.4} m/s^2\n  road holding sigma(x2-z0)  {:>10.4} mm\n  travel       rms(x1-x2)    {:>10.4} mm\n  drive power  mean          {:>10.4} W\n  ISO 2631-1   a_w (Wk)      {:>10.4} m/s^2\n  ISO 2631-1   VDV (Wk)      {:>10.4} m/s^1.75",
            ix.samples,
            ix.comfort_ms2,
            ix.road_holding_mm,
            ix.travel_mm,
            ix.power_w,
            ix.comfort_wk_ms2,
            ix.vdv_m_s175
        ),
        None => println!("indices      (no car_state and damper_state in the bag)"),
    }
    Ok(())
}

/// Flags of `bag-recover`.
#[derive(Debug, Clone, Args)]
pub struct BagRecoverArgs {
    /// The bag directory of a recording that did not finish.
    pub bag: PathBuf,
}

/// `bag-recover`.
pub fn recover(args: &BagRecoverArgs) -> Result<()> {
    let report = match dbw_bag::recover(&args.bag)? {
        dbw_bag::Recovery::Intact { file, messages } => {
            println!(
                "{}: intact, nothing to do ({} holds {messages} messages, its summary and footer, and metadata.yaml is there)",
                args.bag.display(),
                file.display()
            );
            return Ok(());
        }
        dbw_bag::Recovery::Rebuilt(report) => report,
    };
    println!(
        "recovered {} messages up to log time {:.3} s into {} ({}); the damaged file is kept as {}{}",
        report.counts.values().sum::<u64>(),
        report.last_log_time_ns.unwrap_or(0) as f64 * 1e-9,
        report.dir.display(),
        report
            .counts
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", "),
        report.damaged_file.display(),
        report
            .stopped_at
            .map(|s| format!("; reading stopped at: {s}"))
            .unwrap_or_default()
    );
    Ok(())
}
