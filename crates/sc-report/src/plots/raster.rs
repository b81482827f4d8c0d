//! The PNG side of the figures: plotters draws into an RGB buffer, the `png` crate encodes it
//! (and decodes it again, to check a written figure).

use std::io::Cursor;

/// An 8-bit RGB image, rows top to bottom, three bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes, row-major.
    pub pixels: Vec<u8>,
}

impl RgbImage {
    /// The pixels as `[r, g, b]` triples.
    pub fn rgb(&self) -> impl Iterator<Item = [u8; 3]> + '_ {
        self.pixels.chunks_exact(3).map(|p| [p[0], p[1], p[2]])
    }
}

/// Encode an RGB buffer of `width × height` pixels as PNG bytes.
pub(crate) fn encode_rgb(width: u32, height: u32, pixels: &[u8]) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| format!("cannot encode the PNG: {e}"))?;
    writer
        .write_image_data(pixels)
        .map_err(|e| format!("cannot encode the PNG: {e}"))?;
    writer
        .finish()
        .map_err(|e| format!("cannot encode the PNG: {e}"))?;
    Ok(bytes)
}

/// Decode PNG bytes (8-bit RGB or RGBA, as the figures are written) into an [`RgbImage`].
///
/// # Errors
/// A message if the bytes are not a PNG, or not 8-bit RGB/RGBA.
pub fn read_png(bytes: &[u8]) -> Result<RgbImage, String> {
    let mut reader = png::Decoder::new(Cursor::new(bytes))
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let size = reader
        .output_buffer_size()
        .ok_or("the PNG is too large to decode")?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    buf.truncate(info.buffer_size());
    if info.bit_depth != png::BitDepth::Eight {
        return Err(format!("a {:?}-bit PNG, not 8-bit", info.bit_depth));
    }
    let pixels = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        other => return Err(format!("a {other:?} PNG, not RGB")),
    };
    Ok(RgbImage {
        width: info.width,
        height: info.height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_encoded_image_decodes_to_the_same_pixels() {
        let (w, h) = (7, 5);
        let pixels: Vec<u8> = (0..w * h * 3).map(|i| (i * 37 % 251) as u8).collect();
        let bytes = encode_rgb(w, h, &pixels).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        let image = read_png(&bytes).unwrap();
        assert_eq!((image.width, image.height), (w, h));
        assert_eq!(image.pixels, pixels);
        assert_eq!(image.rgb().count(), (w * h) as usize);
    }

    #[test]
    fn bytes_that_are_not_a_png_are_refused() {
        assert!(read_png(b"GIF89a....")
            .unwrap_err()
            .contains("not a readable PNG"));
        assert!(encode_rgb(2, 2, &[0; 5]).is_err());
    }
}
