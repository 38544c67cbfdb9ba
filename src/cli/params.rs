//! `flatcrypt params`: a parameter literal checked and described.

use crate::ckks::{ModuliSpec, Params, ParamsLiteral, SecretDistribution, SecurityLevel};

/// Options of `flatcrypt params`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// log2 of the ring degree N.
    #[arg(long)]
    log_n: u32,
    /// Bit sizes of the ciphertext primes q_0, …, q_L (comma separated).
    #[arg(long, value_delimiter = ',', required = true)]
    moduli: Vec<u32>,
    /// Bit sizes of the special primes P.
    #[arg(long, value_delimiter = ',', default_value = "60")]
    special: Vec<u32>,
    /// log2 of the scale Δ.
    #[arg(long, default_value_t = 40)]
    scale: u32,
    /// Required security: 128, 192 or 256 bits, or "insecure" (tests only).
    #[arg(long, default_value = "128")]
    security: String,
    /// Key-switching digits (default: one per special-prime-sized group).
    #[arg(long)]
    dnum: Option<usize>,
}

pub(super) fn security(s: &str) -> Result<SecurityLevel, String> {
    match s {
        "128" => Ok(SecurityLevel::Bits128),
        "192" => Ok(SecurityLevel::Bits192),
        "256" => Ok(SecurityLevel::Bits256),
        "insecure" => Ok(SecurityLevel::Insecure),
        other => Err(format!(
            "unknown security level {other:?} (128, 192, 256, insecure)"
        )),
    }
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let params = Params::new(ParamsLiteral {
        log_n: a.log_n,
        moduli: ModuliSpec::Bits(a.moduli),
        special: ModuliSpec::Bits(a.special),
        log_scale: a.scale,
        secret: SecretDistribution::UniformTernary,
        security: security(&a.security)?,
        dnum: a.dnum,
    })?;
    print!("{}", describe(&params));
    Ok(())
}

/// The checked parameters, one fact per line.
pub(super) fn describe(p: &Params) -> String {
    let primes = |q: &[u64]| {
        q.iter()
            .map(|q| format!("{q} ({} bits)", 64 - q.leading_zeros()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let security = match p.security_bits() {
        0 => "below 128 bits (INSECURE)".to_string(),
        b => format!("{b}-bit classical (HomomorphicEncryption.org table, ternary secret)"),
    };
    format!(
        "N = 2^{} ({} slots)\nciphertext primes: {}\nspecial primes: {}\nscale: 2^{}\n\
         depth: {} rescalings\nkey-switching digits: {}\nrelinearization digits: {}\nlog2(QP) = {:.1} bits\nsecurity: {}\n\
         fingerprint: {:016x}\n",
        p.literal().log_n,
        p.slots(),
        primes(p.q()),
        primes(p.special_primes()),
        p.literal().log_scale,
        p.max_level(),
        p.dnum(),
        p.relin_dnum(),
        p.log_qp(),
        security,
        p.fingerprint()
    )
}
