//! CDR with the 4-byte encapsulation header, as DDS sends and rosbag2 stores messages.

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why bytes did not decode.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CdrError {
    /// Fewer than the 4 header bytes.
    #[error("message shorter than its CDR header")]
    Short,
    /// An encapsulation other than plain CDR.
    #[error("unsupported CDR encapsulation {0:02x}{1:02x}")]
    Encapsulation(u8, u8),
    /// The body does not match the type.
    #[error("{0}")]
    Body(String),
}

/// `message` as CDR (little endian) with its encapsulation header.
pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(message)
        .map_err(|e| CdrError::Body(e.to_string()))?;
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&CDR_LE);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Decodes CDR with its encapsulation header (either byte order).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::Short);
    }
    let body = &bytes[4..];
    let result = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(CdrError::Encapsulation(a, b)),
    };
    result
        .map(|(m, _)| m)
        .map_err(|e| CdrError::Body(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dbw_msgs::{CarState, Header, Time};

    #[test]
    fn a_message_round_trips() {
        let m = CarState {
            header: Header {
                stamp: Time {
                    sec: 3,
                    nanosec: 5_000_000,
                },
                frame_id: String::new(),
            },
            step: 3005,
            sprung_acceleration_m_s2: -1.25,
            tyre_deflection_m: 0.002,
            ..Default::default()
        };
        let bytes = encode(&m).expect("encodes");
        assert_eq!(&bytes[..4], &CDR_LE);
        // Header: sec (4) nanosec (4) frame_id length (4) + NUL (1) -> 13, then padding to 16
        // for the u64 step.
        assert_eq!(bytes.len(), 4 + 16 + 8 + 9 * 8);
        let back: CarState = decode(&bytes).expect("decodes");
        assert_eq!(back, m);
    }

    #[test]
    fn bad_input_is_refused() {
        assert_eq!(decode::<CarState>(&[0, 1]), Err(CdrError::Short));
        assert_eq!(
            decode::<CarState>(&[0, 9, 0, 0]),
            Err(CdrError::Encapsulation(0, 9))
        );
        assert!(matches!(
            decode::<CarState>(&[0, 1, 0, 0, 1]),
            Err(CdrError::Body(_))
        ));
    }
}
