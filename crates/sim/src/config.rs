//! A scenario from a configuration file: any subset of `scenario.json`'s keys over a base
//! scenario (`relais sim generate DIR --config FILE.json`). Objects merge key by key; any
//! other value, arrays included (events, pauses), replaces the base's. A key the base does
//! not have is refused with its path (`camera.sise`), a value of the wrong kind or out of
//! range with the reason.

use serde_json::Value;

use crate::scenario::{Scenario, SimError};

/// Merges `patch` into `base` at `path`; unknown keys are errors naming their path.
fn merge(base: &mut Value, patch: &Value, path: &str) -> Result<(), SimError> {
    let (Value::Object(b), Value::Object(p)) = (&mut *base, patch) else {
        *base = patch.clone();
        return Ok(());
    };
    for (k, v) in p {
        let at = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match b.get_mut(k) {
            None => {
                let mut known: Vec<&str> = b.keys().map(String::as_str).collect();
                known.sort_unstable();
                return Err(SimError::Format(format!(
                    "{at}: unknown key (expected one of: {})",
                    known.join(", ")
                )));
            }
            Some(slot) if slot.is_object() && v.is_object() => merge(slot, v, &at)?,
            Some(slot) => *slot = v.clone(),
        }
    }
    Ok(())
}

/// The scenario `base` with the keys of the JSON object `config` taking their values.
///
/// ```
/// use relais_sim::{scenario_from_config, Scenario};
/// let base = Scenario::default_with(2010, 60.0)?;
/// let s = scenario_from_config(&base, r#"{"fps": 5, "camera": {"size": [640, 480]}}"#)?;
/// assert_eq!((s.fps, s.camera.size, s.duration_s), (5.0, [640, 480], 60.0));
/// assert!(scenario_from_config(&base, r#"{"camera": {"sise": [1, 1]}}"#).is_err());
/// # Ok::<(), relais_sim::SimError>(())
/// ```
///
/// # Errors
/// [`SimError::Format`] naming the key at fault: unknown, of the wrong kind, or a value the
/// scenario's checks refuse.
pub fn scenario_from_config(base: &Scenario, config: &str) -> Result<Scenario, SimError> {
    let patch: Value =
        serde_json::from_str(config).map_err(|e| SimError::Format(format!("not JSON: {e}")))?;
    if !patch.is_object() {
        return Err(SimError::Format(
            "a JSON object of scenario.json's keys expected".into(),
        ));
    }
    let mut merged = serde_json::to_value(base)
        .map_err(|e| SimError::Format(format!("the base scenario: {e}")))?;
    merge(&mut merged, &patch, "")?;
    let scenario: Scenario = serde_json::from_value(merged).map_err(|e| {
        // serde names the field but not its parent: give the top-level keys given.
        let keys: Vec<&str> = patch
            .as_object()
            .map(|o| o.keys().map(String::as_str).collect())
            .unwrap_or_default();
        SimError::Format(format!("{e} (in {})", keys.join(", ")))
    })?;
    scenario.validate()?;
    Ok(scenario)
}
