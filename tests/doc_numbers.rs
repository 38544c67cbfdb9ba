//! The key numbers `docs/reproduction.md` quotes, recomputed from the code:
//! the predicted per-sample bound and the certified radii of the default
//! plan and of the paper's setting, and the clear loop's final tracking
//! error. A change that moves one of them fails here until the doc is
//! regenerated (with the commands the doc gives).

use flatcrypt::closed_loop::certify::certificate;
use flatcrypt::closed_loop::{Mode, Plan, PlanOptions, SimulateOptions, simulate};
use flatcrypt::flat::systems::Unicycle;
use flatcrypt::scalar::Decryption;

fn doc() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/reproduction.md");
    std::fs::read_to_string(path).unwrap()
}

/// `value` as the doc prints it (`digits` after the point, exponent form)
/// must appear in the doc.
fn quoted(doc: &str, what: &str, value: f64, digits: usize) {
    let text = format!("{value:.digits$e}");
    assert!(
        doc.contains(&text),
        "docs/reproduction.md should quote {what} = {text} (a run gives {value:e})"
    );
}

#[test]
fn reproduction_md_quotes_what_the_code_computes() {
    let doc = doc();
    let system = Unicycle::default();

    // The default run: flooded, Δ = 2^56.
    let plan = Plan::new(&system, &PlanOptions::default()).unwrap();
    quoted(
        &doc,
        "the default predicted bound",
        plan.prediction.error,
        2,
    );
    let cert = certificate(&system, &plan).unwrap();
    quoted(
        &doc,
        "the default radius_state",
        cert.radius_state.unwrap(),
        2,
    );

    // The paper's setting: Δ = 2^40, exact decryption.
    let mut paper = PlanOptions::default();
    paper.ckks.log_scale = 40;
    paper.config.decryption = Decryption::UnfloodedInsecure;
    let plan = Plan::new(&system, &paper).unwrap();
    quoted(
        &doc,
        "the paper setting's predicted bound",
        plan.prediction.error,
        2,
    );
    let cert = certificate(&system, &plan).unwrap();
    quoted(
        &doc,
        "the paper setting's radius_loop",
        cert.radius_loop.unwrap(),
        2,
    );
    quoted(
        &doc,
        "the paper setting's radius_sampled",
        cert.radius_sampled.unwrap(),
        2,
    );

    // The clear loop's final tracking error at 15 s (deterministic).
    let out = std::env::temp_dir().join(format!("flatcrypt-doc-numbers-{}", std::process::id()));
    let opts = SimulateOptions {
        mode: Mode::Clear,
        quiet: true,
        ..SimulateOptions::new(&out)
    };
    let sim = simulate(&system, &opts).unwrap();
    quoted(
        &doc,
        "the clear final tracking error",
        sim.report.final_tracking_error["clear"],
        6,
    );
    let _ = std::fs::remove_dir_all(&out);
}
