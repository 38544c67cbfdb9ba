//! The plant's decryption policy: flooded by default and sized by the dry
//! run's high-probability bound, replies checked against the headers the
//! dry run predicts, a budget of decryptions per key, re-keying. INSECURE
//! small parameters (N = 2^11, Δ = 2^40), speed only.

use flatcrypt::ckks::{CkksError, Flooding, Params, WireError};
use flatcrypt::scalar::{
    Bound, Decryption, Domain, DomainError, Encrypted, FreshEncryption, NoiseModel, Predicted,
    Replies, Tightness,
};

/// At Δ = 2^40 the default flooding would exceed the default precision
/// budget; these tests accept up to 0.1 per slot.
fn flooding(budget: u64) -> Decryption {
    Decryption::Flooded(Flooding {
        budget,
        max_slot_std: 0.1,
        ..Flooding::default()
    })
}

const X: f64 = 0.75;
const Y: f64 = -1.5;

/// The product x·y the cloud would return, on the plant's keys and in the
/// dry run under `tightness` (with `noise` charged to a decryption).
fn product(
    plant: &mut Encrypted,
    tightness: Tightness,
    noise: f64,
) -> (flatcrypt::scalar::Cipher, Bound) {
    let model = NoiseModel::from_params_with(plant.params(), FreshEncryption::SecretKey, tightness)
        .unwrap()
        .with_decryption_noise(noise);
    let mut dry = Predicted::new(model);
    let b = dry.encode(&[X]).unwrap() * &dry.encode(&[Y]).unwrap();
    let c = plant.encode(&[X]).unwrap() * &plant.encode(&[Y]).unwrap();
    (c, b)
}

fn setup(decryption: Decryption) -> (Encrypted, flatcrypt::scalar::Cipher, Bound) {
    let params = Params::insecure_test();
    let mut plant = Encrypted::from_seed_insecure(&params, [3; 32], 1, &[]).unwrap();
    plant.set_decryption(decryption);
    let (_, likely) = product(&mut plant, Tightness::HighProbability, 0.0);
    let mut replies = Replies::default();
    replies.observe(&likely);
    plant.expect_replies(&replies);
    let noise = decryption.added_error(params.n(), replies.max_bound());
    let (c, worst) = product(&mut plant, Tightness::WorstCase, noise);
    (plant, c, worst)
}

#[test]
fn flooded_decryptions_stay_within_the_bound_that_charges_the_flooding() {
    let (mut plant, c, worst) = setup(flooding(1 << 16));
    let bound = worst.decrypted_error().unwrap();
    let unflooded = worst.error().unwrap();
    assert!(
        bound > 100.0 * unflooded,
        "the flooding dominates: {bound:e} vs {unflooded:e}"
    );
    let mut largest = 0.0f64;
    for _ in 0..50 {
        let got = plant.decode(&c).unwrap()[0];
        largest = largest.max((got - X * Y).abs());
    }
    assert!(largest <= bound, "{largest:e} > {bound:e}");
    // Flooding is visible: far above what an exact decryption shows.
    assert!(largest > unflooded, "{largest:e} vs {unflooded:e}");
    let report = plant.decryption_report();
    assert!(report.flooded && report.stat_bits == 30 && report.budget == 1 << 16);
    assert_eq!(report.decryptions, 50);
}

#[test]
fn flooded_decryption_without_a_noise_estimate_is_refused() {
    let params = Params::insecure_test();
    let mut plant = Encrypted::from_seed_insecure(&params, [4; 32], 1, &[]).unwrap();
    let v = plant.encode(&[X]).unwrap();
    assert_eq!(plant.decode(&v), Err(DomainError::NoNoiseEstimate));
    plant.set_decryption(Decryption::UnfloodedInsecure);
    assert!((plant.decode(&v).unwrap()[0] - X).abs() < 1e-6);
    assert!(!plant.decryption_report().flooded);
}

fn reply_bytes(plant: &Encrypted, c: &flatcrypt::scalar::Cipher) -> Vec<u8> {
    c.ciphertext().unwrap().to_bytes(plant.params())
}

/// Byte offsets of the ciphertext body: header, level, scale, degree.
const LEVEL: usize = flatcrypt::ckks::wire::HEADER_LEN;
const SCALE: usize = LEVEL + 1;

#[test]
fn a_reply_with_an_edited_scale_is_refused() {
    let (mut plant, c, _) = setup(flooding(1 << 16));
    let bytes = reply_bytes(&plant, &c);
    assert!(plant.decode_reply(&bytes).is_ok());
    let scale = f64::from_le_bytes(bytes[SCALE..SCALE + 8].try_into().unwrap());
    for edited in [scale * 2.0, scale / 2.0, scale * (1.0 + 1e-6)] {
        let mut b = bytes.clone();
        b[SCALE..SCALE + 8].copy_from_slice(&edited.to_le_bytes());
        assert!(
            matches!(
                plant.decode_reply(&b),
                Err(DomainError::Ckks(CkksError::Wire(
                    WireError::UnexpectedHeader { .. }
                )))
            ),
            "scale {edited:e} accepted"
        );
    }
}

#[test]
fn a_nan_scale_or_a_re_leveled_reply_is_refused() {
    let (mut plant, c, _) = setup(flooding(1 << 16));
    let bytes = reply_bytes(&plant, &c);
    let mut nan = bytes.clone();
    nan[SCALE..SCALE + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    assert!(matches!(
        plant.decode_reply(&nan),
        Err(DomainError::Ckks(CkksError::Wire(
            WireError::ScaleOutOfRange { .. }
        )))
    ));
    // The same value dropped one level: well formed, not what was expected.
    let ct = c.ciphertext().unwrap();
    let dropped = plant.cloud().drop_level(ct, ct.level() - 1).unwrap();
    assert!(matches!(
        plant.decode_reply(&dropped.to_bytes(plant.params())),
        Err(DomainError::Ckks(CkksError::Wire(
            WireError::UnexpectedHeader { .. }
        )))
    ));
    // A fresh value (degree 1, scale Δ) where a product was expected.
    let fresh = plant.encode(&[X]).unwrap();
    assert!(matches!(
        plant.decode_reply(&reply_bytes(&plant, &fresh)),
        Err(DomainError::Ckks(CkksError::Wire(
            WireError::UnexpectedHeader { .. }
        )))
    ));
}

#[test]
fn a_spent_budget_is_refused_until_the_plant_re_keys() {
    let (mut plant, c, worst) = setup(flooding(2));
    plant.decode(&c).unwrap();
    plant.decode(&c).unwrap();
    assert_eq!(plant.decryptions_left(), Some(0));
    assert_eq!(
        plant.decode(&c),
        Err(DomainError::BudgetSpent {
            decryptions: 2,
            budget: 2
        })
    );
    plant.rekey().unwrap();
    assert_eq!(plant.decryptions_left(), Some(2));
    // Values of the old keys are refused; new ones decrypt.
    assert_eq!(plant.decode(&c), Err(DomainError::StaleKeys));
    let (fresh, _) = product(&mut plant, Tightness::WorstCase, 0.0);
    let bound = worst.decrypted_error().unwrap();
    assert!((plant.decode(&fresh).unwrap()[0] - X * Y).abs() <= bound);
    let report = plant.decryption_report();
    assert_eq!((report.decryptions, report.rekeys), (3, 1));
}
