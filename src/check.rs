//! `dfav check`: a scenario's derived quantities and Proposition 2's conditions, printed.

use crate::args::CheckArgs;
use dfav_run::plan::{resolve_scenario, PlanError};
use serde_json::Value;
use std::fmt;
use std::process::ExitCode;

/// Why a scenario could not be checked.
#[derive(Debug)]
pub enum CheckError {
    Scenario(PlanError),
    Json(serde_json::Error),
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CheckError::Scenario(e) => write!(f, "{e}"),
            CheckError::Json(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CheckError {}

impl From<PlanError> for CheckError {
    fn from(e: PlanError) -> CheckError {
        CheckError::Scenario(e)
    }
}

pub fn check(args: CheckArgs) -> Result<ExitCode, CheckError> {
    let (s, origin) = resolve_scenario(&args.scenario.clone().into_request())?;
    let report = supervisor::check(&s);
    let value = serde_json::to_value(&report).map_err(CheckError::Json)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&value).map_err(CheckError::Json)?
        );
    } else {
        println!("{origin}: {}", s.name);
        print_tree(&value, 1);
        let verdict = if report.ok() {
            "all conditions hold".to_string()
        } else {
            format!("{} violation(s)", report.violations.len())
        };
        println!("  => {verdict}");
    }
    Ok(if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print_tree(v: &Value, depth: usize) {
    let pad = "  ".repeat(depth);
    if let Value::Object(map) = v {
        for (k, v) in map {
            match v {
                Value::Object(_) => {
                    println!("{pad}{k}:");
                    print_tree(v, depth + 1);
                }
                Value::Array(items) if items.iter().any(Value::is_object) => {
                    println!("{pad}{k}:");
                    for item in items {
                        println!("{pad}  - {}", compact(item));
                    }
                }
                _ => println!("{pad}{k}: {}", compact(v)),
            }
        }
    }
}

fn compact(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() => format!("{f:.6}"),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}
