//! A real report.json validates against docs/report.schema.json: every
//! required key is there, every key is known, every value has its type.

use flatcrypt::closed_loop::{LoopConfig, Mode, PlanOptions, SimulateOptions, simulate_builtin};
use serde_json::Value;

/// Checks `v` against the subset of JSON Schema the report's schema uses
/// (type, required, properties, additionalProperties, items); returns every
/// violation with its path.
fn check(v: &Value, schema: &Value, path: &str, errors: &mut Vec<String>) {
    let type_ok = |t: &str| match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_u64() || v.is_i64(),
        "number" => v.is_number(),
        "null" => v.is_null(),
        other => panic!("schema type {other} not supported by this check"),
    };
    match &schema["type"] {
        Value::String(t) if !type_ok(t) => errors.push(format!("{path}: not {t}: {v}")),
        Value::Array(ts) if !ts.iter().any(|t| type_ok(t.as_str().unwrap())) => {
            errors.push(format!("{path}: not any of {ts:?}: {v}"))
        }
        _ => {}
    }
    if let Some(obj) = v.as_object() {
        for key in schema["required"].as_array().into_iter().flatten() {
            if !obj.contains_key(key.as_str().unwrap()) {
                errors.push(format!("{path}: missing required {key}"));
            }
        }
        for (k, x) in obj {
            let here = format!("{path}.{k}");
            match (schema["properties"].get(k), &schema["additionalProperties"]) {
                (Some(s), _) => check(x, s, &here, errors),
                (None, Value::Bool(false)) => errors.push(format!("{here}: not in the schema")),
                (None, s @ Value::Object(_)) => check(x, s, &here, errors),
                _ => {}
            }
        }
    }
    if let (Some(items), Some(s)) = (v.as_array(), schema.get("items")) {
        for (i, x) in items.iter().enumerate() {
            check(x, s, &format!("{path}[{i}]"), errors);
        }
    }
}

fn schema() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/report.schema.json"
    ));
    serde_json::from_str(&text.unwrap()).unwrap()
}

fn report_of(mode: Mode) -> Value {
    let out =
        std::env::temp_dir().join(format!("flatcrypt-schema-{}-{mode:?}", std::process::id()));
    let opts = SimulateOptions {
        mode,
        plan: PlanOptions {
            config: LoopConfig {
                horizon: 0.3,
                ..LoopConfig::default()
            },
            ..PlanOptions::default()
        },
        quiet: true,
        seed: Some([6; 32]),
        ..SimulateOptions::new(&out)
    };
    simulate_builtin("unicycle", &opts).unwrap();
    let report = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap());
    let _ = std::fs::remove_dir_all(&out);
    report.unwrap()
}

#[test]
fn reports_of_every_mode_validate_against_the_schema() {
    let schema = schema();
    for mode in [Mode::All, Mode::Clear] {
        let report = report_of(mode);
        let mut errors = Vec::new();
        check(&report, &schema, "report", &mut errors);
        assert!(errors.is_empty(), "{mode:?}: {errors:#?}");
        // What was not measured is absent, never 0.
        let encrypted = mode == Mode::All;
        for key in ["latency_ms", "bytes_per_step", "decryption", "commands"] {
            assert_eq!(report.get(key).is_some(), encrypted, "{mode:?}: {key}");
        }
    }
}

#[test]
fn the_check_catches_a_wrong_report() {
    let schema = schema();
    let mut report = report_of(Mode::Clear);
    report["steps"] = Value::String("many".into());
    report.as_object_mut().unwrap().remove("system");
    report["surprise"] = Value::Bool(true);
    let mut errors = Vec::new();
    check(&report, &schema, "report", &mut errors);
    assert_eq!(errors.len(), 3, "{errors:#?}");
}
