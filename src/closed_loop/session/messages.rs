//! The session protocol's messages: a fixed header (magic, kind, the public
//! plan's fingerprint, a sequence number) and a bounded list of byte blobs
//! (ciphertexts, keys, the public plan). Decoding validates every length
//! against what is left, so no input can make it panic or over-allocate.

use super::SessionError;

/// First bytes of every session message.
pub const MAGIC: [u8; 4] = *b"FCS1";
/// Header: magic, kind, fingerprint, sequence number, blob count.
pub const HEADER_BYTES: usize = 4 + 1 + 8 + 8 + 4;
/// Most blobs a message may carry (a sample carries a handful of values;
/// a setup its gains).
pub const MAX_BLOBS: usize = 256;

/// What a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Plant → cloud, once: public plan, evaluation keys, encrypted gains.
    Setup = 1,
    /// Cloud → plant: the session is open.
    Ready = 2,
    /// Plant → cloud: one sample's values.
    Sample = 3,
    /// Cloud → plant: the sample's answer.
    Reply = 4,
    /// Cloud → plant: the message was refused (the blob says why).
    Refused = 5,
    /// Plant → cloud: the plant leaves; the cloud frees the session.
    Close = 6,
}

impl Kind {
    fn from_u8(b: u8) -> Result<Kind, SessionError> {
        Ok(match b {
            1 => Kind::Setup,
            2 => Kind::Ready,
            3 => Kind::Sample,
            4 => Kind::Reply,
            5 => Kind::Refused,
            6 => Kind::Close,
            other => return Err(SessionError::UnknownKind(other)),
        })
    }
}

/// A decoded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// What it is.
    pub kind: Kind,
    /// `PublicPlan::fingerprint` of the session it belongs to.
    pub fingerprint: u64,
    /// Sample number (0 for setup and ready).
    pub seq: u64,
    /// Its payload.
    pub blobs: Vec<Vec<u8>>,
}

impl Message {
    /// The wire form.
    pub fn to_bytes(&self) -> Vec<u8> {
        let len = HEADER_BYTES + self.blobs.iter().map(|b| 4 + b.len()).sum::<usize>();
        let mut out = Vec::with_capacity(len);
        out.extend_from_slice(&MAGIC);
        out.push(self.kind as u8);
        out.extend_from_slice(&self.fingerprint.to_le_bytes());
        out.extend_from_slice(&self.seq.to_le_bytes());
        out.extend_from_slice(&(self.blobs.len() as u32).to_le_bytes());
        for b in &self.blobs {
            out.extend_from_slice(&(b.len() as u32).to_le_bytes());
            out.extend_from_slice(b);
        }
        out
    }

    /// Reads a message, validating every length.
    pub fn from_bytes(bytes: &[u8]) -> Result<Message, SessionError> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(4, "magic")? != MAGIC {
            return Err(SessionError::BadMagic);
        }
        let kind = Kind::from_u8(r.take(1, "kind")?[0])?;
        let fingerprint = r.u64("fingerprint")?;
        let seq = r.u64("sequence number")?;
        let count = r.u32("blob count")? as usize;
        if count > MAX_BLOBS {
            return Err(SessionError::TooManyBlobs {
                count,
                max: MAX_BLOBS,
            });
        }
        let mut blobs = Vec::with_capacity(count);
        for _ in 0..count {
            let len = r.u32("blob length")? as usize;
            blobs.push(r.take(len, "blob")?.to_vec());
        }
        if r.at != bytes.len() {
            return Err(SessionError::Trailing(bytes.len() - r.at));
        }
        Ok(Message {
            kind,
            fingerprint,
            seq,
            blobs,
        })
    }

    /// A refusal of a message of session `fingerprint`, saying why.
    pub fn refused(fingerprint: u64, seq: u64, why: &SessionError) -> Message {
        Message {
            kind: Kind::Refused,
            fingerprint,
            seq,
            blobs: vec![why.to_string().into_bytes()],
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], SessionError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or(SessionError::Truncated { what })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, SessionError> {
        let mut b = [0u8; 8];
        b.copy_from_slice(self.take(8, what)?);
        Ok(u64::from_le_bytes(b))
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, SessionError> {
        let mut b = [0u8; 4];
        b.copy_from_slice(self.take(4, what)?);
        Ok(u32::from_le_bytes(b))
    }
}
