//! A PNG reader for the images fluxmap writes: 8-bit RGB, filter type 0, zlib stored blocks
//! (what `io::export::encode_png` writes). Every chunk's CRC and the zlib Adler-32 are checked,
//! so an image that reads here is a well-formed PNG.

use fluxmap::io::export::{adler32, crc32};

/// A decoded image: width, height and its pixels, row by row.
pub struct Decoded {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[u8; 3]>,
}

impl Decoded {
    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.pixels[y * self.width + x]
    }
}

fn be32(b: &[u8]) -> u32 {
    u32::from_be_bytes(b[..4].try_into().expect("four bytes"))
}

/// Decodes `png`, panicking with the reason on anything this reader does not expect.
pub fn decode(png: &[u8]) -> Decoded {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    let (mut i, mut idat, mut size) = (8, Vec::new(), None);
    while i < png.len() {
        let len = be32(&png[i..]) as usize;
        let kind = &png[i + 4..i + 8];
        let data = &png[i + 8..i + 8 + len];
        assert_eq!(
            be32(&png[i + 8 + len..]),
            crc32(&png[i + 4..i + 8 + len]),
            "CRC"
        );
        match kind {
            b"IHDR" => {
                assert_eq!(&data[8..13], &[8, 2, 0, 0, 0], "8-bit RGB, no interlace");
                size = Some((be32(data) as usize, be32(&data[4..]) as usize));
            }
            b"IDAT" => idat.extend_from_slice(data),
            _ => {}
        }
        i += 12 + len;
    }
    let (width, height) = size.expect("an IHDR chunk");
    let raw = inflate_stored(&idat);
    assert_eq!(raw.len(), height * (3 * width + 1), "image data size");
    let mut pixels = Vec::with_capacity(width * height);
    for row in raw.chunks(3 * width + 1) {
        assert_eq!(row[0], 0, "filter type none");
        pixels.extend(row[1..].chunks(3).map(|p| [p[0], p[1], p[2]]));
    }
    Decoded {
        width,
        height,
        pixels,
    }
}

fn inflate_stored(z: &[u8]) -> Vec<u8> {
    assert_eq!(z[0] & 0x0F, 8, "deflate");
    let (mut i, mut out) = (2, Vec::new());
    loop {
        assert_eq!(z[i] >> 1, 0, "stored block");
        let len = u16::from_le_bytes([z[i + 1], z[i + 2]]) as usize;
        assert_eq!(!(len as u16), u16::from_le_bytes([z[i + 3], z[i + 4]]));
        out.extend_from_slice(&z[i + 5..i + 5 + len]);
        let last = z[i] & 1 == 1;
        i += 5 + len;
        if last {
            break;
        }
    }
    assert_eq!(be32(&z[i..]), adler32(&out), "Adler-32");
    out
}
