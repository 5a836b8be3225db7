//! `--objective "min wh_per_km subject to accel_0_50_s <= 8 and top_speed_kmh >= 80"`: pick the
//! best sweep point under constraints and say why — or, when no point meets them, say so and
//! name the closest point.
//!
//! Works on the JSON points of a sweep, so a merged sweep is judged by the same code.

use serde::Serialize;
use serde_json::{Map, Value};

use super::{ObjectiveProblem, StudyError};

/// A point as the sweep reports it: swept keys and summary keys by name.
pub type Point = Map<String, Value>;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Min,
    Max,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Le,
    Ge,
    Lt,
    Gt,
}

impl Op {
    pub fn text(self) -> &'static str {
        match self {
            Op::Le => "<=",
            Op::Ge => ">=",
            Op::Lt => "<",
            Op::Gt => ">",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub key: String,
    pub op: Op,
    pub bound: f64,
}

impl Constraint {
    fn text(&self) -> String {
        format!("{} {} {}", self.key, self.op.text(), self.bound)
    }

    fn holds(&self, value: f64) -> bool {
        match self.op {
            Op::Le => value <= self.bound,
            Op::Ge => value >= self.bound,
            Op::Lt => value < self.bound,
            Op::Gt => value > self.bound,
        }
    }

    /// How far a value misses, relative to the bound (0 when met; infinite when the point has
    /// no value, e.g. a speed it never reaches).
    fn miss(&self, value: Option<f64>) -> f64 {
        let Some(v) = value else {
            return f64::INFINITY;
        };
        if self.holds(v) {
            return 0.0;
        }
        (v - self.bound).abs() / self.bound.abs().max(1e-9)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    pub text: String,
    pub sense: Sense,
    pub key: String,
    pub constraints: Vec<Constraint>,
}

impl Objective {
    /// `min|max KEY [subject to KEY OP NUMBER [and KEY OP NUMBER]…]`, OP one of `<= >= < >`.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let bad = |problem| {
            Err(StudyError::BadObjective {
                text: text.to_string(),
                problem,
            })
        };
        let trimmed = text.trim();
        let (head, tail) = match trimmed.split_once(" subject to ") {
            Some((h, t)) => (h, Some(t)),
            None => (trimmed, None),
        };
        let words: Vec<&str> = head.split_whitespace().collect();
        let sense = match words.first() {
            Some(&"min") => Sense::Min,
            Some(&"max") => Sense::Max,
            _ => return bad(ObjectiveProblem::NoSense),
        };
        if words.len() != 2 {
            return bad(ObjectiveProblem::NotOneKey);
        }
        let mut constraints = Vec::new();
        for condition in tail.into_iter().flat_map(|t| t.split(" and ")) {
            // Two-character operators first, so `<=` is not read as `<`.
            let found = [Op::Le, Op::Ge, Op::Lt, Op::Gt]
                .into_iter()
                .find_map(|op| condition.split_once(op.text()).map(|(k, b)| (op, k, b)));
            let Some((op, key, bound)) = found else {
                return bad(ObjectiveProblem::NoOperator {
                    condition: condition.to_string(),
                });
            };
            let key = key.trim();
            let Ok(bound) = bound.trim().parse::<f64>() else {
                return bad(ObjectiveProblem::BoundNotANumber {
                    bound: bound.trim().to_string(),
                });
            };
            if key.is_empty() || key.contains(char::is_whitespace) || !bound.is_finite() {
                return bad(ObjectiveProblem::NotKeyOpNumber {
                    condition: condition.to_string(),
                });
            }
            constraints.push(Constraint {
                key: key.to_string(),
                op,
                bound,
            });
        }
        Ok(Self {
            text: trimmed.to_string(),
            sense,
            key: words[1].to_string(),
            constraints,
        })
    }

    /// Every key the objective reads.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.key.as_str()).chain(self.constraints.iter().map(|c| c.key.as_str()))
    }
}

/// A point's value for a key: the key itself (swept keys are dotted names), else a dotted path
/// into nested summary groups (`off_cycle.time_s`). `None` for null ("not reached").
pub fn lookup(point: &Point, key: &str) -> Option<f64> {
    if let Some(v) = point.get(key) {
        return v.as_f64();
    }
    let mut parts = key.split('.');
    let mut node = point.get(parts.next()?)?;
    for part in parts {
        node = node.get(part)?;
    }
    node.as_f64()
}

fn has_key(point: &Point, key: &str) -> bool {
    if point.contains_key(key) {
        return true;
    }
    let mut parts = key.split('.');
    let Some(mut node) = parts.next().and_then(|p| point.get(p)) else {
        return false;
    };
    for part in parts {
        match node.get(part) {
            Some(next) => node = next,
            None => return false,
        }
    }
    true
}

/// The objective's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Best {
    pub objective: String,
    /// Some point meets every constraint; `point` is the best of them. Otherwise `point` is the
    /// closest (smallest total relative miss).
    pub satisfied: bool,
    pub index: Option<u64>,
    pub point: Option<Point>,
    pub why: String,
}

fn describe_point(point: &Point, swept: &[String]) -> String {
    swept
        .iter()
        .map(|k| {
            format!(
                "{k} = {}",
                point.get(k).map_or("?".into(), Value::to_string)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn value_text(v: Option<f64>) -> String {
    v.map_or("not reached".into(), |x| format!("{x:.4}"))
}

/// Judge the valid points (those without an `error`) of a sweep. `swept` names the swept keys,
/// to describe points. Refuses an objective naming a key no point has.
pub fn evaluate(
    objective: &Objective,
    points: &[Point],
    swept: &[String],
) -> Result<Best, StudyError> {
    let valid: Vec<&Point> = points.iter().filter(|p| !p.contains_key("error")).collect();
    let verdict = |satisfied, point: Option<&Point>, why: String| Best {
        objective: objective.text.clone(),
        satisfied,
        index: point.and_then(|p| p.get("index")).and_then(Value::as_u64),
        point: point.cloned(),
        why,
    };
    let Some(first) = valid.first() else {
        return Ok(verdict(
            false,
            None,
            format!(
                "no point satisfies {}: every one of the {} points was refused (see their `error`)",
                objective.text,
                points.len()
            ),
        ));
    };
    if let Some(key) = objective.keys().find(|k| !has_key(first, k)) {
        return Err(StudyError::UnknownObjectiveKey {
            key: key.to_string(),
        });
    }
    let meets = |p: &Point| {
        objective
            .constraints
            .iter()
            .all(|c| lookup(p, &c.key).is_some_and(|v| c.holds(v)))
    };
    // Better-than, as a strict order on objective values: min prefers smaller.
    let better = |a: f64, b: f64| match objective.sense {
        Sense::Min => a < b,
        Sense::Max => a > b,
    };
    let mut best: Option<(&Point, f64)> = None;
    let mut feasible = 0usize;
    for &p in &valid {
        let Some(v) = lookup(p, &objective.key) else {
            continue;
        };
        if !meets(p) {
            continue;
        }
        feasible += 1;
        // Ties keep the first point in grid order, so the answer does not depend on sharding.
        if best.map_or(true, |(_, b)| better(v, b)) {
            best = Some((p, v));
        }
    }
    let constraints_text = objective
        .constraints
        .iter()
        .map(Constraint::text)
        .collect::<Vec<_>>()
        .join(" and ");

    let Some((point, value)) = best else {
        // Closest: least total relative miss; ties by grid order.
        let miss = |p: &Point| -> f64 {
            objective
                .constraints
                .iter()
                .map(|c| c.miss(lookup(p, &c.key)))
                .sum()
        };
        let closest = valid
            .iter()
            .copied()
            .min_by(|a, b| miss(a).total_cmp(&miss(b)))
            .expect("valid is not empty");
        let misses: Vec<String> = objective
            .constraints
            .iter()
            .filter(|c| c.miss(lookup(closest, &c.key)) > 0.0)
            .map(|c| format!("{} = {}", c.key, value_text(lookup(closest, &c.key))))
            .collect();
        let target = if constraints_text.is_empty() {
            format!("a value for {}", objective.key)
        } else {
            constraints_text.clone()
        };
        return Ok(verdict(
            false,
            Some(closest),
            format!(
                "no point satisfies {target}; closest: {} with {}",
                describe_point(closest, swept),
                misses.join(", ")
            ),
        ));
    };

    // Why: which constraints shut out the points that would have been better.
    let excluded: Vec<&Point> = valid
        .iter()
        .copied()
        .filter(|p| lookup(p, &objective.key).is_some_and(|v| better(v, value)))
        .collect();
    let sense_word = match objective.sense {
        Sense::Min => "lowest",
        Sense::Max => "highest",
    };
    let mut why = format!(
        "{sense_word} {} = {value:.4} at {}",
        objective.key,
        describe_point(point, swept)
    );
    if objective.constraints.is_empty() {
        why.push_str(&format!(" over all {} valid points", valid.len()));
    } else {
        why.push_str(&format!(
            ", among the {feasible} of {} valid points that satisfy {constraints_text}",
            valid.len()
        ));
        if excluded.is_empty() {
            why.push_str("; no constraint binds: it is the unconstrained optimum too");
        } else {
            let reasons: Vec<String> = objective
                .constraints
                .iter()
                .filter_map(|c| {
                    let failing = excluded
                        .iter()
                        .filter(|p| c.miss(lookup(p, &c.key)) > 0.0)
                        .count();
                    (failing > 0).then(|| format!("{} fail {}", failing, c.text()))
                })
                .collect();
            why.push_str(&format!(
                "; of the {} points with a better {}, {}",
                excluded.len(),
                objective.key,
                reasons.join(", ")
            ));
        }
    }
    Ok(verdict(true, Some(point), why))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_issue_example() {
        let o =
            Objective::parse("min wh_per_km subject to accel_0_50_s <= 8 and top_speed_kmh >= 80")
                .unwrap();
        assert_eq!(o.sense, Sense::Min);
        assert_eq!(o.key, "wh_per_km");
        assert_eq!(o.constraints.len(), 2);
        assert_eq!(o.constraints[1].op, Op::Ge);
        assert_eq!(o.constraints[1].bound, 80.0);
        let problem = |text: &str| match Objective::parse(text) {
            Err(StudyError::BadObjective { problem, .. }) => problem,
            other => panic!("{text}: {other:?}"),
        };
        assert_eq!(problem("lowest wh_per_km"), ObjectiveProblem::NoSense);
        assert_eq!(
            problem("min wh_per_km subject to x = 3"),
            ObjectiveProblem::NoOperator {
                condition: "x = 3".into()
            }
        );
        assert_eq!(
            problem("min wh_per_km subject to x <= y"),
            ObjectiveProblem::BoundNotANumber { bound: "y".into() }
        );
        assert_eq!(
            Objective::parse("lowest wh_per_km")
                .unwrap_err()
                .to_string(),
            "--objective \"lowest wh_per_km\": it starts with min or max \
             (expected `min|max KEY [subject to KEY <= NUMBER and …]`)"
        );
    }

    fn point(index: u64, g: f64, wh: f64, accel: Option<f64>) -> Point {
        let mut p = Point::new();
        p.insert("index".into(), index.into());
        p.insert("g".into(), g.into());
        p.insert("wh_per_km".into(), wh.into());
        p.insert("accel_0_50_s".into(), accel.map_or(Value::Null, Into::into));
        p
    }

    #[test]
    fn picks_the_best_feasible_point_and_names_the_binding_constraint() {
        let pts = vec![
            point(0, 3.0, 150.0, Some(12.0)),
            point(1, 6.0, 160.0, Some(7.0)),
            point(2, 9.0, 170.0, Some(5.0)),
        ];
        let o = Objective::parse("min wh_per_km subject to accel_0_50_s <= 8").unwrap();
        let best = evaluate(&o, &pts, &["g".into()]).unwrap();
        assert!(best.satisfied);
        assert_eq!(best.index, Some(1));
        assert!(
            best.why.contains("1 fail accel_0_50_s <= 8"),
            "{}",
            best.why
        );
    }

    #[test]
    fn an_unmeetable_constraint_names_the_closest_point() {
        let pts = vec![
            point(0, 3.0, 150.0, Some(12.0)),
            point(1, 6.0, 160.0, None),
            point(2, 9.0, 170.0, Some(5.0)),
        ];
        let o = Objective::parse("min wh_per_km subject to accel_0_50_s <= 2").unwrap();
        let best = evaluate(&o, &pts, &["g".into()]).unwrap();
        assert!(!best.satisfied);
        assert_eq!(best.index, Some(2));
        assert!(
            best.why.starts_with("no point satisfies accel_0_50_s <= 2"),
            "{}",
            best.why
        );
        assert!(best.why.contains("g = 9.0"), "{}", best.why);
        let unknown = Objective::parse("min wh_per_kmh").unwrap();
        assert!(matches!(
            evaluate(&unknown, &pts, &[]),
            Err(StudyError::UnknownObjectiveKey { key }) if key == "wh_per_kmh"
        ));
    }
}
