//! Framed byte messages between plant and cloud, in process or over TCP.
//!
//! The loop exchanges opaque byte frames (serialized ciphertexts), so the
//! same plant/cloud code runs in one process for simulations and across a
//! socket for a real deployment. Every endpoint counts the payload bytes it
//! sends and receives, which gives `bytes_per_step` in the report. A peer is
//! untrusted: oversized, truncated or missing frames are errors, never
//! panics or unbounded allocations.

use std::io::{BufReader, BufWriter, Read, Write};
use std::net::{TcpListener, TcpStream, ToSocketAddrs};
use std::sync::mpsc;
use std::time::Duration;

/// Default bound on one frame (256 MiB): above the largest evaluation-key
/// set we expect, far below what would exhaust memory.
pub const DEFAULT_MAX_FRAME: u64 = 1 << 28;

/// Size of the TCP frame header: the payload length as little-endian `u64`.
pub const HEADER_BYTES: usize = 8;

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
    /// The connection ended inside a header or payload.
    #[error("truncated {part}: got {got} of {expected} bytes")]
    Truncated {
        /// `"header"` or `"payload"`.
        part: &'static str,
        /// Bytes the frame should have had.
        expected: u64,
        /// Bytes actually read.
        got: u64,
    },
    /// Socket error (including read timeouts).
    #[error("transport I/O: {0}")]
    Io(#[from] std::io::Error),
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

/// A TCP link: each frame is an 8-byte little-endian length, then the payload.
#[derive(Debug)]
pub struct Tcp {
    reader: BufReader<TcpStream>,
    writer: BufWriter<TcpStream>,
    max_frame: u64,
    counters: ByteCounters,
}

impl Tcp {
    /// Wrap a connected stream (Nagle disabled: frames are latency-bound).
    pub fn from_stream(stream: TcpStream, max_frame: u64) -> Result<Tcp, TransportError> {
        stream.set_nodelay(true)?;
        Ok(Tcp {
            reader: BufReader::new(stream.try_clone()?),
            writer: BufWriter::new(stream),
            max_frame,
            counters: ByteCounters::default(),
        })
    }

    /// Connect to a listening peer (the plant connecting to the cloud).
    pub fn connect(addr: impl ToSocketAddrs, max_frame: u64) -> Result<Tcp, TransportError> {
        Tcp::from_stream(TcpStream::connect(addr)?, max_frame)
    }

    /// Accept one peer on a listener (the cloud waiting for the plant).
    pub fn accept(listener: &TcpListener, max_frame: u64) -> Result<Tcp, TransportError> {
        let (stream, _) = listener.accept()?;
        Tcp::from_stream(stream, max_frame)
    }

    /// Give up on a silent peer after `timeout` (`None`: wait forever).
    pub fn set_read_timeout(&self, timeout: Option<Duration>) -> Result<(), TransportError> {
        Ok(self.reader.get_ref().set_read_timeout(timeout)?)
    }
}

/// Read into `buf` until full or EOF; returns the bytes read.
fn read_full(reader: &mut impl Read, buf: &mut [u8]) -> Result<usize, std::io::Error> {
    let mut got = 0;
    while got < buf.len() {
        match reader.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

impl Transport for Tcp {
    fn send(&mut self, frame: &[u8]) -> Result<(), TransportError> {
        let len = frame.len() as u64;
        check_len(len, self.max_frame)?;
        self.writer.write_all(&len.to_le_bytes())?;
        self.writer.write_all(frame)?;
        self.writer.flush()?;
        self.counters.count_sent(frame.len());
        Ok(())
    }

    fn recv(&mut self) -> Result<Vec<u8>, TransportError> {
        let mut header = [0u8; HEADER_BYTES];
        match read_full(&mut self.reader, &mut header)? {
            0 => return Err(TransportError::Closed),
            HEADER_BYTES => {}
            got => {
                return Err(TransportError::Truncated {
                    part: "header",
                    expected: HEADER_BYTES as u64,
                    got: got as u64,
                });
            }
        }
        let len = u64::from_le_bytes(header);
        check_len(len, self.max_frame)?;
        // Bounded by max_frame above; read_to_end grows only as data arrives.
        let mut frame = Vec::new();
        let got = (&mut self.reader).take(len).read_to_end(&mut frame)?;
        if (got as u64) < len {
            return Err(TransportError::Truncated {
                part: "payload",
                expected: len,
                got: got as u64,
            });
        }
        self.counters.count_received(frame.len());
        Ok(frame)
    }

    fn counters(&self) -> ByteCounters {
        self.counters
    }
}
