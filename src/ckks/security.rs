//! The HomomorphicEncryption.org security table (uniform ternary secret,
//! σ ≈ 3.2): the largest log2(Q·P) per ring degree and security level.

/// A security target for [`super::ParamsLiteral`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SecurityLevel {
    /// 128-bit classical security.
    Bits128,
    /// 192-bit classical security.
    Bits192,
    /// 256-bit classical security.
    Bits256,
    /// No check at all: FOR TESTS ONLY.
    Insecure,
}

impl SecurityLevel {
    /// The level in bits (0 for `Insecure`).
    pub fn bits(self) -> u32 {
        match self {
            SecurityLevel::Bits128 => 128,
            SecurityLevel::Bits192 => 192,
            SecurityLevel::Bits256 => 256,
            SecurityLevel::Insecure => 0,
        }
    }
}

const TABLE: [(u32, [u32; 3]); 6] = [
    (10, [27, 19, 14]),
    (11, [54, 37, 29]),
    (12, [109, 75, 58]),
    (13, [218, 152, 118]),
    (14, [438, 305, 237]),
    (15, [881, 611, 476]),
];

/// Largest admissible log2(Q·P) for N = 2^log_n at `level`; `None` for
/// `Insecure` or a degree the table does not cover.
pub fn max_log_qp(log_n: u32, level: SecurityLevel) -> Option<u32> {
    let col = match level {
        SecurityLevel::Bits128 => 0,
        SecurityLevel::Bits192 => 1,
        SecurityLevel::Bits256 => 2,
        SecurityLevel::Insecure => return None,
    };
    TABLE
        .iter()
        .find(|(l, _)| *l == log_n)
        .map(|(_, row)| row[col])
}

/// The highest table level that log2(Q·P) = `log_qp` satisfies at N = 2^log_n.
pub fn achieved(log_n: u32, log_qp: f64) -> Option<SecurityLevel> {
    [
        SecurityLevel::Bits256,
        SecurityLevel::Bits192,
        SecurityLevel::Bits128,
    ]
    .into_iter()
    .find(|&l| max_log_qp(log_n, l).is_some_and(|m| log_qp <= m as f64))
}
