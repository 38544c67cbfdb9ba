//! Framed byte messages between plant and cloud in one process: the
//! session protocol's embedded link (its tests run a cloud on another
//! thread over it). Over a network the same messages travel on the Zenoh
//! link (`closed_loop::net`, feature `net`). Every endpoint counts the
//! payload bytes it sends and receives; oversized frames are errors, never
//! unbounded allocations.

use std::sync::mpsc;

/// Default bound on one frame (256 MiB): above the largest evaluation-key
/// set we expect, far below what would exhaust memory.
pub const DEFAULT_MAX_FRAME: u64 = 1 << 28;

/// Why a frame could not be sent or received.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The peer hung up cleanly between frames.
    #[error("peer closed the connection")]
    Closed,
    /// A frame exceeds the configured maximum (sent or announced by the peer).
    #[error("frame of {len} bytes exceeds the maximum of {max}")]
    FrameTooLarge {
        /// Announced or attempted length.
        len: u64,
        /// Configured maximum.
        max: u64,
    },
}

/// Payload bytes and frames moved by one endpoint. Subtract two snapshots
/// ([`ByteCounters::since`]) to get one sample's traffic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ByteCounters {
    /// Payload bytes sent (plant side: up).
    pub sent: u64,
    /// Payload bytes received (plant side: down).
    pub received: u64,
    /// Frames sent.
    pub frames_sent: u64,
    /// Frames received.
    pub frames_received: u64,
}

impl ByteCounters {
    /// Traffic since an earlier snapshot of the same endpoint.
    pub fn since(&self, earlier: &ByteCounters) -> ByteCounters {
        ByteCounters {
            sent: self.sent.saturating_sub(earlier.sent),
            received: self.received.saturating_sub(earlier.received),
            frames_sent: self.frames_sent.saturating_sub(earlier.frames_sent),
            frames_received: self.frames_received.saturating_sub(earlier.frames_received),
        }
    }

    fn count_sent(&mut self, len: usize) {
        self.sent += len as u64;
        self.frames_sent += 1;
    }

    fn count_received(&mut self, len: usize) {
        self.received += len as u64;
        self.frames_received += 1;
    }
}

/// One end of a plant–cloud link carrying whole byte frames in order.
///
/// After any error other than [`TransportError::FrameTooLarge`] on `send`,
/// the link may be out of sync and should be dropped.
pub trait Transport {
    /// Send one frame.
    fn send(&mut self, frame: &[u8]) -> Result<(), TransportError>;
    /// Block until the next frame arrives.
    fn recv(&mut self) -> Result<Vec<u8>, TransportError>;
    /// Traffic so far on this endpoint.
    fn counters(&self) -> ByteCounters;
}

fn check_len(len: u64, max: u64) -> Result<(), TransportError> {
    if len > max {
        return Err(TransportError::FrameTooLarge { len, max });
    }
    Ok(())
}

/// An in-process link over channels: the simulation default (the cloud may
/// run on another thread, or be stepped on the same one).
#[derive(Debug)]
pub struct InProcess {
    tx: mpsc::Sender<Vec<u8>>,
    rx: mpsc::Receiver<Vec<u8>>,
    max_frame: u64,
    counters: ByteCounters,
}

impl InProcess {
    /// Two connected endpoints (plant, cloud) with a frame size bound.
    pub fn pair(max_frame: u64) -> (InProcess, InProcess) {
        let (tx_a, rx_b) = mpsc::channel();
        let (tx_b, rx_a) = mpsc::channel();
        let end = |tx, rx| InProcess {
            tx,
            rx,
            max_frame,
            counters: ByteCounters::default(),
        };
        (end(tx_a, rx_a), end(tx_b, rx_b))
    }
}

impl Transport for InProcess {
    fn send(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        check_len(frame.len() as u64, self.max_frame)?;
        self.tx
            .send(frame.to_vec())
            .map_err(|_| TransportError::Closed)?;
        self.counters.count_sent(frame.len());
        Ok(())
    }

    fn recv(&mut self) -> Result<Vec<u8>, TransportError> {
        let frame = self.rx.recv().map_err(|_| TransportError::Closed)?;
        self.counters.count_received(frame.len());
        Ok(frame)
    }

    fn counters(&self) -> ByteCounters {
        self.counters
    }
}
