//! The framed messages of a plant–cloud session, and their codec.
//!
//! Every message is a fixed header and an opaque body. The header names the
//! session, orders the messages (sequence number) and ties them to one plan
//! (its fingerprint), so the cloud can reject a stray, stale or replayed
//! message before it touches a ciphertext. The body is whatever the plug-in
//! service puts there (serialized ciphertexts, evaluation keys); this layer
//! only bounds its size.
//!
//! Layout, little-endian, [`HEADER_BYTES`] = 36 bytes then the body:
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `FCNT` |
//! | 4..6 | version (`u16`, [`VERSION`]) |
//! | 6 | kind ([`Kind`]) |
//! | 7 | reserved, 0 |
//! | 8..16 | session id (`u64`; 0 in a setup request) |
//! | 16..24 | sequence number (`u64`) |
//! | 24..32 | plan fingerprint (`u64`) |
//! | 32..36 | body length (`u32`), equal to the bytes that follow |

/// First bytes of every message: rejects non-flatcrypt traffic at once.
pub const MAGIC: [u8; 4] = *b"FCNT";
/// Codec version; a peer speaking another one is rejected, not guessed at.
pub const VERSION: u16 = 1;
/// Size of the fixed header.
pub const HEADER_BYTES: usize = 36;
/// Longest text carried by an error reply (longer texts are cut).
pub const MAX_ERROR_TEXT: usize = 1024;

/// What a message asks for or answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// Plant → cloud: open a session (body: the plan's public part and the
    /// evaluation keys).
    Setup = 1,
    /// Plant → cloud: one sample (body: the uplink ciphertexts).
    Step = 2,
    /// Plant → cloud: the plant is done; free the session.
    Close = 3,
    /// Cloud → plant: the answer to a setup, step or close.
    Ok = 4,
    /// Cloud → plant: the request was refused (body: [`ErrorCode`] + text).
    Error = 5,
}

impl Kind {
    fn from_byte(b: u8) -> Option<Kind> {
        Some(match b {
            1 => Kind::Setup,
            2 => Kind::Step,
            3 => Kind::Close,
            4 => Kind::Ok,
            5 => Kind::Error,
            _ => return None,
        })
    }
}

/// The fixed part of every message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// What the message is.
    pub kind: Kind,
    /// The session it belongs to (assigned by the cloud at setup; 0 before).
    pub session: u64,
    /// Strictly increasing per session on the plant's side; a reply repeats
    /// its request's number.
    pub seq: u64,
    /// Fingerprint of the plan the session was opened with.
    pub fingerprint: u64,
}

/// Why bytes are not a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than a header.
    #[error("message of {len} bytes is shorter than the {HEADER_BYTES}-byte header")]
    TooShort {
        /// Bytes received.
        len: usize,
    },
    /// Does not start with [`MAGIC`].
    #[error("not a flatcrypt message (bad magic)")]
    BadMagic,
    /// Another codec version.
    #[error("codec version {got}, this build speaks {VERSION}")]
    Version {
        /// Version announced by the peer.
        got: u16,
    },
    /// Unknown kind byte.
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    /// The reserved byte is not zero.
    #[error("reserved header byte is {0}, not 0")]
    Reserved(u8),
    /// Body longer than the configured bound (announced or actual).
    #[error("body of {len} bytes exceeds the maximum of {max}")]
    Oversized {
        /// Announced or actual length.
        len: u64,
        /// Configured bound.
        max: u64,
    },
    /// The announced body length is not what follows the header.
    #[error("header announces {declared} body bytes, {actual} follow")]
    LengthMismatch {
        /// Length in the header.
        declared: u64,
        /// Bytes after the header.
        actual: u64,
    },
}

/// A decoded message borrowing its body from the received bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Message<'a> {
    /// The header.
    pub header: Header,
    /// The opaque body.
    pub body: &'a [u8],
}

/// Serialize a message. Fails only when the body exceeds `max_body` (or
/// `u32::MAX`), so an oversized message is never put on the wire.
pub fn encode(header: &Header, body: &[u8], max_body: usize) -> Result<Vec<u8>, DecodeError> {
    let max = max_body.min(u32::MAX as usize);
    if body.len() > max {
        return Err(DecodeError::Oversized {
            len: body.len() as u64,
            max: max as u64,
        });
    }
    let mut out = Vec::with_capacity(HEADER_BYTES + body.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.push(header.kind as u8);
    out.push(0);
    out.extend_from_slice(&header.session.to_le_bytes());
    out.extend_from_slice(&header.seq.to_le_bytes());
    out.extend_from_slice(&header.fingerprint.to_le_bytes());
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(body);
    Ok(out)
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    let mut word = [0u8; 8];
    word.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(word)
}

/// Parse and check a message; the body is bounded by `max_body`.
pub fn decode(bytes: &[u8], max_body: usize) -> Result<Message<'_>, DecodeError> {
    if bytes.len() < HEADER_BYTES {
        return Err(DecodeError::TooShort { len: bytes.len() });
    }
    if bytes[0..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != VERSION {
        return Err(DecodeError::Version { got: version });
    }
    let kind = Kind::from_byte(bytes[6]).ok_or(DecodeError::UnknownKind(bytes[6]))?;
    if bytes[7] != 0 {
        return Err(DecodeError::Reserved(bytes[7]));
    }
    let declared = u32::from_le_bytes([bytes[32], bytes[33], bytes[34], bytes[35]]) as u64;
    if declared > max_body as u64 {
        return Err(DecodeError::Oversized {
            len: declared,
            max: max_body as u64,
        });
    }
    let body = &bytes[HEADER_BYTES..];
    if body.len() as u64 != declared {
        return Err(DecodeError::LengthMismatch {
            declared,
            actual: body.len() as u64,
        });
    }
    Ok(Message {
        header: Header {
            kind,
            session: u64_at(bytes, 8),
            seq: u64_at(bytes, 16),
            fingerprint: u64_at(bytes, 24),
        },
        body,
    })
}

/// Why the cloud refused a request: the first two bytes of an
/// [`Kind::Error`] body, so a plant can tell a lost session (re-key) from a
/// malformed message (a bug) without parsing text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum ErrorCode {
    /// The request did not decode (see [`DecodeError`]).
    Malformed = 1,
    /// The request's body exceeds the cloud's bound.
    Oversized = 2,
    /// No such session (never opened, closed, timed out, or the cloud
    /// restarted): open a new one.
    UnknownSession = 3,
    /// The fingerprint differs from the session's plan.
    Fingerprint = 4,
    /// A sequence number not above the last one seen (replayed or late).
    Sequence = 5,
    /// The key expression does not match the header (kind or session id),
    /// or the kind is not a request.
    Misrouted = 6,
    /// The cloud's session table is full.
    Busy = 7,
    /// The service refused the body (its own error, as text).
    Service = 8,
    /// The code in a reply is not one of these.
    Unknown = 0xFFFF,
}

impl ErrorCode {
    fn from_u16(v: u16) -> ErrorCode {
        match v {
            1 => ErrorCode::Malformed,
            2 => ErrorCode::Oversized,
            3 => ErrorCode::UnknownSession,
            4 => ErrorCode::Fingerprint,
            5 => ErrorCode::Sequence,
            6 => ErrorCode::Misrouted,
            7 => ErrorCode::Busy,
            8 => ErrorCode::Service,
            _ => ErrorCode::Unknown,
        }
    }
}

/// Body of an error reply: the code, then the reason as UTF-8 (cut to
/// [`MAX_ERROR_TEXT`] bytes on a character boundary).
pub fn encode_error(code: ErrorCode, text: &str) -> Vec<u8> {
    let mut cut = text.len().min(MAX_ERROR_TEXT);
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    let mut out = (code as u16).to_le_bytes().to_vec();
    out.extend_from_slice(&text.as_bytes()[..cut]);
    out
}

/// Read an error reply's body; never fails (a short body is
/// [`ErrorCode::Unknown`], invalid UTF-8 is replaced).
pub fn decode_error(body: &[u8]) -> (ErrorCode, String) {
    if body.len() < 2 {
        return (ErrorCode::Unknown, String::new());
    }
    let code = ErrorCode::from_u16(u16::from_le_bytes([body[0], body[1]]));
    let end = body.len().min(2 + MAX_ERROR_TEXT);
    (code, String::from_utf8_lossy(&body[2..end]).into_owned())
}
