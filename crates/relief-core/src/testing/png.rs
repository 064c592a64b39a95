//! Hostile PNG headers: a real PNG's bytes with its IHDR rewritten to claim another size,
//! and the CRC-32 that keeps a rewritten chunk consistent.

/// The PNG `bytes` with its IHDR claiming `w`×`h` (and a CRC to match), so that a reader
/// sees a consistent header for an image the data does not hold. `bytes` must start with
/// the PNG signature and the IHDR chunk (the first 33 bytes of any PNG).
pub fn png_claiming(bytes: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut b = bytes.to_vec();
    assert_eq!(&b[12..16], b"IHDR", "not a PNG starting with its IHDR chunk");
    b[16..20].copy_from_slice(&w.to_be_bytes());
    b[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    b
}

/// CRC-32 (IEEE, reflected, as PNG chunks use) of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc ^= byte as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}
