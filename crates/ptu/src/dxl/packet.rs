//! Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, status packets, an incremental
//! packet reader for the emulator ([`PacketReader`]) and one for the driver
//! ([`StatusReader`]; the driver writes instructions through `dynamixel2`, but reads statuses
//! with this reader: `dynamixel2` 0.9.1's own panics on a length field below 2, found by
//! fuzzing, and drops a stuffing byte after `FF FF FF FD`).
//!
//! Packets: `FF FF FD 00 | ID | LEN_L LEN_H | INST | params… | CRC_L CRC_H`, LEN = bytes after
//! the length field (stuffed parameters + 3 for an instruction, + 4 for a status, whose INST is
//! `0x55` followed by the error byte). The CRC covers everything from the first `FF` to the last
//! parameter, after stuffing, and is sent low byte first.

/// The CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0, no reflection, no final XOR
/// (CRC-16/UMTS, also called BUYPASS).
///
/// ```
/// use sightline_ptu::dxl::packet::crc16;
/// assert_eq!(crc16(b"123456789"), 0xFEE8); // the catalogue check value
/// assert_eq!(crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]), 0x4E19); // ping ID 1
/// ```
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// The header every packet starts with.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// Broadcast ID.
pub const BROADCAST: u8 = 0xFE;

/// Append `params` to `out` with byte stuffing: after every `FF FF FD` an extra `FD`.
///
/// ```
/// use sightline_ptu::dxl::packet::stuff;
/// let mut out = Vec::new();
/// stuff(&[0x01, 0xFF, 0xFF, 0xFD, 0x02], &mut out);
/// assert_eq!(out, [0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0x02]);
/// ```
pub fn stuff(params: &[u8], out: &mut Vec<u8>) {
    let start = out.len();
    for &b in params {
        out.push(b);
        let n = out.len() - start;
        if n >= 3 && out[out.len() - 3..] == [0xFF, 0xFF, 0xFD] {
            out.push(0xFD);
        }
    }
}

/// Remove byte stuffing: drop the `FD` after each `FF FF FD FD`.
pub fn unstuff(stuffed: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(stuffed.len());
    let mut i = 0;
    while i < stuffed.len() {
        out.push(stuffed[i]);
        if i >= 2 && i + 1 < stuffed.len() && stuffed[i - 2..=i + 1] == [0xFF, 0xFF, 0xFD, 0xFD] {
            i += 1; // skip the stuffing byte
        }
        i += 1;
    }
    out
}

/// A whole packet: header, `id`, length, `inst`, `body` (for a status: error byte + params),
/// stuffed, with its CRC.
///
/// ```
/// use sightline_ptu::dxl::packet::encode;
/// // WRITE ID 1, Goal Position (116) = 2048 (notes §2.2, checked against the e-manual).
/// let p = encode(1, 0x03, &[0x74, 0x00, 0x00, 0x08, 0x00, 0x00]);
/// assert_eq!(p, [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03,
///                0x74, 0x00, 0x00, 0x08, 0x00, 0x00, 0x42, 0x89]);
/// ```
pub fn encode(id: u8, inst: u8, body: &[u8]) -> Vec<u8> {
    let mut p = Vec::with_capacity(body.len() + 12);
    p.extend_from_slice(&HEADER);
    p.push(id);
    p.extend_from_slice(&[0, 0]);
    p.push(inst);
    stuff(body, &mut p);
    let len = (p.len() - 7 + 2) as u16;
    p[5..7].copy_from_slice(&len.to_le_bytes());
    let crc = crc16(&p);
    p.extend_from_slice(&crc.to_le_bytes());
    p
}

/// A status packet from `id` with `error` and `params`.
pub fn status(id: u8, error: u8, params: &[u8]) -> Vec<u8> {
    let mut body = Vec::with_capacity(params.len() + 1);
    body.push(error);
    body.extend_from_slice(params);
    // Stuffing never reaches the error byte (it is never 0xFF), so stuffing the body is the
    // same as stuffing the parameters.
    encode(id, 0x55, &body)
}

/// An instruction packet as received.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Instruction {
    /// Packet ID (0xFE broadcast).
    pub id: u8,
    /// Instruction code.
    pub inst: u8,
    /// Parameters, unstuffed.
    pub params: Vec<u8>,
    /// Whether the CRC matched.
    pub crc_ok: bool,
}

/// Reads instruction packets out of a byte stream: skips garbage before a header, waits for
/// the whole packet, checks the CRC, unstuffs.
///
/// ```
/// use sightline_ptu::dxl::packet::{PacketReader, encode};
/// let mut r = PacketReader::default();
/// let ping = encode(1, 0x01, &[]);
/// r.push(&[0x00, 0x42]); // garbage
/// r.push(&ping[..5]);
/// assert_eq!(r.next_packet(), None);
/// r.push(&ping[5..]);
/// let p = r.next_packet().unwrap();
/// assert_eq!((p.id, p.inst, p.crc_ok), (1, 0x01, true));
/// ```
#[derive(Debug, Clone, Default)]
pub struct PacketReader {
    buf: Vec<u8>,
}

/// The longest packet accepted (the X-series receive buffer is of this order).
const MAX_PACKET: usize = 1024;

impl PacketReader {
    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Drop everything buffered.
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// The next complete packet, if one has arrived.
    pub fn next_packet(&mut self) -> Option<Instruction> {
        // Bounded: every pass removes at least one byte or returns.
        loop {
            let start = find_header(&self.buf);
            self.buf.drain(..start);
            if self.buf.len() < 8 {
                return None;
            }
            if self.buf[..4] != HEADER {
                self.buf.drain(..1);
                continue;
            }
            let len = usize::from(u16::from_le_bytes([self.buf[5], self.buf[6]]));
            if !(3..=MAX_PACKET).contains(&len) {
                self.buf.drain(..1);
                continue;
            }
            let total = 7 + len;
            if self.buf.len() < total {
                return None;
            }
            let packet: Vec<u8> = self.buf.drain(..total).collect();
            let crc = u16::from_le_bytes([packet[total - 2], packet[total - 1]]);
            return Some(Instruction {
                id: packet[4],
                inst: packet[7],
                params: unstuff(&packet[8..total - 2]),
                crc_ok: crc == crc16(&packet[..total - 2]),
            });
        }
    }
}

/// A status packet as received by the driver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    /// The servo's ID.
    pub id: u8,
    /// The error byte: bit 7 the alert bit, bits 0–6 the error number of the instruction.
    pub error: u8,
    /// The parameters, unstuffed.
    pub params: Vec<u8>,
}

impl Status {
    /// The alert bit: the servo has a hardware error (read Hardware Error Status).
    pub fn alert(&self) -> bool {
        self.error & 0x80 != 0
    }

    /// The error number (bits 0–6): 0 when the instruction was carried out.
    pub fn error_number(&self) -> u8 {
        self.error & 0x7F
    }
}

/// Reads status packets out of the byte stream from a bus: skips garbage before a header,
/// waits for the whole packet, refuses (one packet at a time, then goes on) a packet with a bad
/// CRC, an instruction other than `0x55` (Status) or no error byte, and unstuffs.
///
/// ```
/// use sightline_ptu::dxl::packet::{StatusReader, status};
/// let mut r = StatusReader::default();
/// let s = status(1, 0x80, &[0xFF, 0xFF, 0xFD, 0x07]);
/// r.push(&[0x42]); // garbage
/// r.push(&s[..6]);
/// assert_eq!(r.next_status(), None);
/// r.push(&s[6..]);
/// let got = r.next_status().unwrap().unwrap();
/// assert_eq!((got.id, got.alert(), got.params), (1, true, vec![0xFF, 0xFF, 0xFD, 0x07]));
/// // A length field of 0 (no instruction, no error byte) is skipped as garbage, never a panic.
/// r.push(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x00, 0x00, 0x55, 0x00, 0x00, 0x00]);
/// assert_eq!(r.next_status(), None);
/// ```
#[derive(Debug, Clone, Default)]
pub struct StatusReader {
    packets: PacketReader,
}

impl StatusReader {
    /// Append received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.packets.push(bytes);
    }

    /// Drop everything buffered (the driver does when it sends an instruction).
    pub fn clear(&mut self) {
        self.packets.clear();
    }

    /// The next complete packet: `Some(Ok(status))`, `Some(Err(why))` for a packet that is no
    /// valid status (a one-line reason), `None` until more bytes arrive.
    pub fn next_status(&mut self) -> Option<Result<Status, String>> {
        let p = self.packets.next_packet()?;
        let head = format!("packet from ID {} (instruction 0x{:02X})", p.id, p.inst);
        Some(if !p.crc_ok {
            Err(format!("{head} has a bad CRC"))
        } else if p.inst != 0x55 {
            Err(format!("{head} is not a status (0x55)"))
        } else if let Some((&error, params)) = p.params.split_first() {
            Ok(Status {
                id: p.id,
                error,
                params: params.to_vec(),
            })
        } else {
            Err(format!("{head} has no error byte"))
        })
    }
}

/// The first index at which a header (or a prefix of one, at the end) starts.
fn find_header(buf: &[u8]) -> usize {
    (0..buf.len())
        .find(|&i| {
            let n = HEADER.len().min(buf.len() - i);
            buf[i..i + n] == HEADER[..n]
        })
        .unwrap_or(buf.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worked_frames_of_the_notes() {
        // Notes §2.2 (checked against the ROBOTIS e-manual's READ example and DynamixelSDK).
        assert_eq!(
            encode(1, 0x02, &[0x84, 0x00, 0x04, 0x00]),
            [
                0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15
            ]
        );
        let sync = [
            0x74, 0x00, 0x04, 0x00, 0x01, 0x00, 0x08, 0x00, 0x00, 0x02, 0x00, 0x08, 0x00, 0x00,
        ];
        let p = encode(BROADCAST, 0x83, &sync);
        assert_eq!(&p[..8], [0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83]);
        assert_eq!(&p[p.len() - 2..], [0x68, 0x4C]);
        // Ping ID 1 as dynamixel2 sends it (notes §2.6).
        assert_eq!(
            encode(1, 0x01, &[]),
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
    }

    #[test]
    fn stuffing_round_trips_and_counts_in_the_length() {
        // A WRITE whose data holds FF FF FD: LEN grows by the stuffing byte (notes §2.1).
        let data = [0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x00];
        let p = encode(1, 0x03, &data);
        assert_eq!(u16::from_le_bytes([p[5], p[6]]), 6 + 1 + 3);
        assert_eq!(&p[10..14], [0xFF, 0xFF, 0xFD, 0xFD]);
        let mut r = PacketReader::default();
        r.push(&p);
        let got = r.next_packet().unwrap();
        assert!(got.crc_ok);
        assert_eq!(got.params, data);
        // Our CRC agrees with dynamixel2's (an independent implementation).
        assert_eq!(
            crc16(&p[..p.len() - 2]),
            dynamixel2::checksum::calculate_checksum(0, &p[..p.len() - 2])
        );
    }

    #[test]
    fn a_corrupt_packet_is_flagged_not_lost_in_the_stream() {
        let mut p = encode(2, 0x01, &[]);
        let n = p.len();
        p[n - 1] ^= 0xFF;
        let mut r = PacketReader::default();
        r.push(&p);
        r.push(&encode(1, 0x01, &[]));
        assert!(!r.next_packet().unwrap().crc_ok);
        assert!(r.next_packet().unwrap().crc_ok);
        assert_eq!(r.next_packet(), None);
    }
}
