//! The effects a simulated run applied, as the JSON its log stores (the ground truth system
//! identification is checked against).

use upright_sim::effects::EffectRecord;

/// `records` as a JSON array of `{kind, target, declared, parameters}` objects.
pub fn records_json(records: &[EffectRecord]) -> String {
    let list: Vec<serde_json::Value> = records
        .iter()
        .map(|r| {
            let parameters: serde_json::Map<String, serde_json::Value> = r
                .parameters
                .iter()
                .map(|(k, v)| ((*k).to_string(), serde_json::json!(v)))
                .collect();
            serde_json::json!({
                "kind": r.kind,
                "target": r.target,
                "declared": r.declared,
                "parameters": parameters,
            })
        })
        .collect();
    serde_json::Value::Array(list).to_string()
}
