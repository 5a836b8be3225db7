//! A bag's speed topic as a drive cycle: `std_msgs/Float64` (`reference_speed`, m/s, timed by
//! when it was recorded) or `ev_plant/VehicleState` (its `speed_mps`, timed by its header), so a
//! recorded test drive can be driven again offline or replayed into the graph.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{bail, Context as _};

use super::reader::Bag;
use crate::cycle::Cycle;
use crate::ros::msgs::{Float64, RosType, VehicleState};

fn type_of<M: RosType>() -> String {
    format!("{}/msg/{}", M::PACKAGE, M::NAME)
}

/// The bag topic `wanted` names: itself, `/wanted`, or the one topic ending in `/wanted` (a
/// recording under a namespace).
pub fn resolve_topic<'a>(bag: &'a Bag, wanted: &str) -> anyhow::Result<&'a str> {
    let absolute = if wanted.starts_with('/') {
        wanted.to_string()
    } else {
        format!("/{wanted}")
    };
    if let Some(t) = bag.topics().find(|t| *t == absolute) {
        return Ok(t);
    }
    let suffix = format!("/{}", wanted.trim_start_matches('/'));
    let matches: Vec<&str> = bag.topics().filter(|t| t.ends_with(&suffix)).collect();
    match matches.as_slice() {
        [one] => Ok(one),
        [] => bail!(
            "{}: no topic `{wanted}` (topics: {})",
            bag.dir.display(),
            bag.topics().collect::<Vec<_>>().join(", ")
        ),
        many => bail!(
            "{}: `{wanted}` is ambiguous ({}); give the full name",
            bag.dir.display(),
            many.join(", ")
        ),
    }
}

/// The speed topic to drive: `wanted`, or with none the bag's `reference_speed` (Float64) if
/// it has one, else its first `ev_plant/VehicleState` topic — what `simulate --bag` and the
/// plant's recordings carry.
pub fn speed_topic(bag: &Bag, wanted: Option<&str>) -> anyhow::Result<String> {
    if let Some(wanted) = wanted.filter(|w| !w.is_empty()) {
        return Ok(resolve_topic(bag, wanted)?.to_string());
    }
    let (float, state) = (type_of::<Float64>(), type_of::<VehicleState>());
    let of_type = |type_name: &str, suffix: &str| {
        bag.topics()
            .find(|t| bag.topic_type(t) == Some(type_name) && t.ends_with(suffix))
            .map(str::to_string)
    };
    of_type(&float, "/reference_speed")
        .or_else(|| of_type(&state, ""))
        .with_context(|| {
            format!(
                "{}: no speed topic (a {float} reference_speed or a {state}) among {}",
                bag.dir.display(),
                bag.topics().collect::<Vec<_>>().join(", ")
            )
        })
}

/// The samples `(t_ns, speed_mps)` of the speed topic ([`speed_topic`]) in the bag at `dir`,
/// in time order, with the topic's name.
pub fn speed_samples(dir: &Path, topic: Option<&str>) -> anyhow::Result<(String, Vec<(u64, f64)>)> {
    let bag = Bag::open(dir)?;
    let topic = speed_topic(&bag, topic)?;
    let type_name = bag.topic_type(&topic).unwrap_or_default().to_string();
    let (float, state) = (type_of::<Float64>(), type_of::<VehicleState>());
    if type_name != float && type_name != state {
        bail!("{topic} is {type_name}; a speed topic is {float} or {state}");
    }
    let mut samples = Vec::new();
    bag.visit(&mut |m| {
        if m.topic != topic {
            return Ok(());
        }
        samples.push(if type_name == float {
            (m.log_time_ns, m.decode::<Float64>()?.data)
        } else {
            let s: VehicleState = m.decode()?;
            (s.header.stamp.to_ns(), s.speed_mps)
        });
        Ok(())
    })?;
    samples.sort_by_key(|&(t, _)| t);
    Ok((topic, samples))
}

/// The cycle a bag's speed topic describes: time from its first sample, one sample per
/// distinct time (the last one when a time repeats, as a republished state does). The cycle
/// is checked as a CSV cycle is (finite, non-negative speed, at least two samples). Its name
/// ends with the topic it was read from.
pub fn load_cycle(dir: &Path, topic: Option<&str>) -> anyhow::Result<Cycle> {
    let (topic, samples) = speed_samples(dir, topic)?;
    let origin = samples.first().map_or(0, |&(t, _)| t);
    let mut csv = String::from("time_s,speed_mps\n");
    let mut last_t: Option<u64> = None;
    let mut rows: Vec<(u64, f64)> = Vec::with_capacity(samples.len());
    for (t, v) in samples {
        if last_t == Some(t) {
            rows.last_mut().expect("a previous row").1 = v;
        } else {
            rows.push((t, v));
        }
        last_t = Some(t);
    }
    for (t, v) in rows {
        // Seconds as exact decimal text, so a sample at 3 s is 3.0 (not 3e9 × 1e-9) and a bag
        // of a cycle reproduces the cycle; Display of f64 round-trips the speed exactly.
        let dt = t - origin;
        writeln!(csv, "{}.{:09},{v}", dt / 1_000_000_000, dt % 1_000_000_000)
            .expect("write to String");
    }
    let source = format!("{}:{topic}", dir.display());
    let mut cycle = Cycle::parse_csv(&csv, &source)
        .with_context(|| format!("{source}: not a usable speed trace"))?;
    cycle.name = format!(
        "{}{}",
        dir.file_name().unwrap_or_default().to_string_lossy(),
        topic.replace('/', ":")
    );
    Ok(cycle)
}

/// Every `ev_plant/VehicleState` of `topic` in the bag at `dir`, in stamp order: a recorded
/// drive as measured data (`ev_plant compare --measured BAG`).
pub fn vehicle_states(dir: &Path, topic: &str) -> anyhow::Result<(String, Vec<VehicleState>)> {
    let bag = Bag::open(dir)?;
    let topic = resolve_topic(&bag, topic)?.to_string();
    let type_name = bag.topic_type(&topic).unwrap_or_default().to_string();
    if type_name != type_of::<VehicleState>() {
        bail!("{topic} is {type_name}, not {}", type_of::<VehicleState>());
    }
    let mut states = Vec::new();
    bag.visit(&mut |m| {
        if m.topic == topic {
            states.push(m.decode::<VehicleState>()?);
        }
        Ok(())
    })?;
    states.sort_by_key(|s| s.header.stamp.to_ns());
    // A republished state (lockstep waiting) repeats its stamp: keep one.
    states.dedup_by_key(|s| s.header.stamp.to_ns());
    Ok((topic, states))
}
