//! The Rust metrics against `models/pamd/evaluate.py` on the committed fixtures
//! (tests/fixtures/eval, written by tests/python/make_eval_fixtures.py): kinematic beats
//! exactly, BAS, its other-song chance, PFC and diversity to float precision.

use pamd::eval::bas::{beat_align_score, kinematic_beats};
use pamd::eval::dance::positions;
use pamd::eval::diversity::diversity;
use pamd::eval::pfc::pfc;
use pamd::motion::io::{LoadOptions, load};
use serde_json::Value;
use std::path::PathBuf;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/eval")
}

fn frames(v: &Value) -> Vec<usize> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_u64().expect("a frame") as usize)
        .collect()
}

fn close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1e-3),
        "{what}: Rust {got}, evaluate.py {want}"
    );
}

#[test]
fn metrics_match_evaluate_py() {
    let text = std::fs::read_to_string(fixtures().join("expected.json")).expect("expected.json");
    let expected: Value = serde_json::from_str(&text).expect("json");
    let mut all_pos = Vec::new();
    let mut all_beats = Vec::new();
    let mut all_kin = Vec::new();
    for d in expected["dances"].as_array().expect("dances") {
        let file = fixtures().join(d["file"].as_str().expect("file"));
        let motion = load(&file, &LoadOptions::default()).expect("fixture dance");
        let pos = positions(&motion);
        let kin = kinematic_beats(&pos);
        assert_eq!(kin, frames(&d["kinematic_beats"]), "{}", file.display());
        let beats = frames(&d["beats"]);
        close(
            "bas",
            beat_align_score(&beats, &kin),
            d["bas"].as_f64().expect("bas"),
            1e-9,
        );
        close(
            "pfc",
            pfc(&pos).expect("frames"),
            d["pfc"].as_f64().expect("pfc"),
            1e-3,
        );
        all_pos.push(pos);
        all_beats.push(beats);
        all_kin.push(kin);
    }
    // evaluate.py's scores(): every dance against its own beats and against the next
    // dance's (all three are different songs), PFC mean, diversity across dances.
    let s = &expected["scores"];
    let n = all_pos.len();
    let mean = |f: &dyn Fn(usize) -> f64| (0..n).map(f).sum::<f64>() / n as f64;
    close(
        "mean bas",
        mean(&|i| beat_align_score(&all_beats[i], &all_kin[i])),
        s["bas"].as_f64().expect("bas"),
        1e-9,
    );
    close(
        "chance",
        mean(&|i| beat_align_score(&all_beats[(i + 1) % n], &all_kin[i])),
        s["bas_chance"].as_f64().expect("chance"),
        1e-9,
    );
    let refs: Vec<&[_]> = all_pos.iter().map(Vec::as_slice).collect();
    close(
        "diversity",
        diversity(&refs).expect("three dances"),
        s["diversity"].as_f64().expect("diversity"),
        1e-4,
    );
}
