//! 8-bit grey image files (std feature): binary and ASCII PGM (P5, P2; maxval ≤ 255) read
//! and written here, PNG (grey, grey+alpha, RGB, RGBA, palette; 8 or 16 bits, converted
//! to 8-bit luma Y = 0.299 R + 0.587 G + 0.114 B) through the `png` crate, and JPEG
//! (baseline and progressive, grey or colour, decoded to luma) through `zune-jpeg`.
//! [`read_image`] converts 16-bit PNG down; [`read_image_8bit`], for recordings whose
//! frames must be the camera's 8-bit output, refuses it.

use crate::{ImageError, ImageView};
use std::fmt;
use std::io::{BufRead, Read, Write};
use std::path::Path;

/// An owned 8-bit grey image, row-major, stride = width.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    /// Pixels.
    pub pixels: Vec<u8>,
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
}

impl GrayImage {
    /// A borrowed view.
    ///
    /// # Errors
    /// [`ImageError`] if the fields are inconsistent.
    pub fn view(&self) -> Result<ImageView<'_, u8>, ImageError> {
        ImageView::new(&self.pixels, self.width, self.height, self.width)
    }
}

/// Why an image file could not be read or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be opened, read or written.
    Io(std::io::Error),
    /// Not a PGM / PNG / JPEG file this reader understands, or a malformed header.
    BadHeader,
    /// A valid file of an unsupported kind (maxval above 255, PNG bit depths below 8…).
    Unsupported,
    /// The pixel data ends early.
    Truncated,
    /// The image is empty or too large.
    BadSize,
    /// The PNG decoder or encoder failed.
    Png(String),
    /// The JPEG decoder failed.
    Jpeg(String),
    /// A 16-bit image where 8 bits are required ([`read_image_8bit`]).
    SixteenBit,
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IoError::Io(e) => write!(f, "I/O error: {e}"),
            IoError::BadHeader => write!(f, "not a PGM, PNG or JPEG file, or a malformed header"),
            IoError::Unsupported => write!(f, "unsupported image format variant"),
            IoError::Truncated => write!(f, "pixel data ends early"),
            IoError::BadSize => write!(f, "image size is zero or too large"),
            IoError::Png(e) => write!(f, "PNG: {e}"),
            IoError::Jpeg(e) => write!(f, "JPEG: {e}"),
            IoError::SixteenBit => write!(f, "16-bit image: 8-bit frames are required"),
        }
    }
}

impl std::error::Error for IoError {}

impl From<std::io::Error> for IoError {
    fn from(e: std::io::Error) -> Self {
        IoError::Io(e)
    }
}

/// Largest image accepted by the readers (pixels): 64 Mpixel.
const MAX_PIXELS: usize = 1 << 26;

fn size(width: usize, height: usize) -> Result<usize, IoError> {
    let n = width.checked_mul(height).ok_or(IoError::BadSize)?;
    if n == 0 || n > MAX_PIXELS {
        return Err(IoError::BadSize);
    }
    Ok(n)
}

/// Reads the next header token of a PGM, skipping white space and `#` comments.
fn token(r: &mut impl BufRead) -> Result<usize, IoError> {
    let mut text = Vec::new();
    let mut in_comment = false;
    loop {
        let mut byte = [0u8];
        if r.read(&mut byte)? == 0 {
            break;
        }
        let c = byte[0];
        if in_comment {
            in_comment = c != b'\n' && c != b'\r';
            continue;
        }
        if c == b'#' {
            in_comment = true;
            continue;
        }
        if c.is_ascii_whitespace() {
            if text.is_empty() {
                continue;
            }
            break;
        }
        if !c.is_ascii_digit() || text.len() > 9 {
            return Err(IoError::BadHeader);
        }
        text.push(c);
    }
    std::str::from_utf8(&text)
        .ok()
        .and_then(|t| t.parse().ok())
        .ok_or(IoError::BadHeader)
}

/// Decodes a PGM (P5 binary or P2 ASCII) from bytes.
///
/// # Errors
/// [`IoError`] for malformed, unsupported, truncated or oversized files.
pub fn decode_pgm(bytes: &[u8]) -> Result<GrayImage, IoError> {
    let mut r = std::io::BufReader::new(bytes);
    let mut magic = [0u8; 2];
    r.read_exact(&mut magic).map_err(|_| IoError::BadHeader)?;
    let binary = match &magic {
        b"P5" => true,
        b"P2" => false,
        _ => return Err(IoError::BadHeader),
    };
    let width = token(&mut r)?;
    let height = token(&mut r)?;
    let maxval = token(&mut r)?;
    let n = size(width, height)?;
    if maxval == 0 || maxval > 255 {
        return Err(IoError::Unsupported);
    }
    let mut pixels = vec![0u8; n];
    if binary {
        r.read_exact(&mut pixels).map_err(|_| IoError::Truncated)?;
    } else {
        for p in pixels.iter_mut() {
            let v = token(&mut r).map_err(|_| IoError::Truncated)?;
            *p = u8::try_from(v.min(maxval)).map_err(|_| IoError::BadHeader)?;
        }
    }
    if maxval != 255 {
        for p in pixels.iter_mut() {
            *p = ((u32::from(*p) * 255 + maxval as u32 / 2) / maxval as u32).min(255) as u8;
        }
    }
    Ok(GrayImage {
        pixels,
        width,
        height,
    })
}

/// Encodes a binary PGM (P5, maxval 255).
pub fn encode_pgm(image: &ImageView<'_, u8>) -> Vec<u8> {
    let mut out = format!("P5\n{} {}\n255\n", image.width(), image.height()).into_bytes();
    for y in 0..image.height() {
        if let Some(row) = image.row(y) {
            out.extend_from_slice(row);
        }
    }
    out
}

/// Decodes a PNG into 8-bit luma.
///
/// # Errors
/// [`IoError::Png`] from the decoder, [`IoError::Unsupported`] for bit depths below 8,
/// [`IoError::BadSize`].
pub fn decode_png(bytes: &[u8]) -> Result<GrayImage, IoError> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| IoError::Png(e.to_string()))?;
    let (width, height) = (reader.info().width as usize, reader.info().height as usize);
    let n = size(width, height)?;
    let mut buf = vec![0u8; reader.output_buffer_size().ok_or(IoError::BadSize)?];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| IoError::Png(e.to_string()))?;
    let channels = frame.color_type.samples();
    let bytes_per_sample = match frame.bit_depth {
        png::BitDepth::Eight => 1,
        png::BitDepth::Sixteen => 2,
        _ => return Err(IoError::Unsupported),
    };
    let data = &buf[..frame.buffer_size()];
    let sample = |i: usize| -> f32 {
        if bytes_per_sample == 2 {
            f32::from(u16::from(data[2 * i]) << 8 | u16::from(data[2 * i + 1])) / 257.0
        } else {
            f32::from(data[i])
        }
    };
    let mut pixels = vec![0u8; n];
    for (k, p) in pixels.iter_mut().enumerate() {
        let base = k * channels;
        let luma = match channels {
            1 | 2 => sample(base),
            _ => 0.299 * sample(base) + 0.587 * sample(base + 1) + 0.114 * sample(base + 2),
        };
        *p = luma.round().clamp(0.0, 255.0) as u8;
    }
    Ok(GrayImage {
        pixels,
        width,
        height,
    })
}

/// Encodes an 8-bit grey PNG.
///
/// # Errors
/// [`IoError::Png`] from the encoder, [`IoError::BadSize`].
pub fn encode_png(image: &ImageView<'_, u8>) -> Result<Vec<u8>, IoError> {
    let (w, h) = (image.width(), image.height());
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(
            &mut out,
            u32::try_from(w).map_err(|_| IoError::BadSize)?,
            u32::try_from(h).map_err(|_| IoError::BadSize)?,
        );
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| IoError::Png(e.to_string()))?;
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            if let Some(row) = image.row(y) {
                data.extend_from_slice(row);
            }
        }
        writer
            .write_image_data(&data)
            .map_err(|e| IoError::Png(e.to_string()))?;
    }
    Ok(out)
}

/// Decodes a JPEG (baseline or progressive; grey, YCbCr, CMYK) to 8-bit luma.
///
/// # Errors
/// [`IoError::Jpeg`] from the decoder, [`IoError::BadSize`].
pub fn decode_jpeg(bytes: &[u8]) -> Result<GrayImage, IoError> {
    use zune_core::bytestream::ZCursor;
    use zune_core::colorspace::ColorSpace;
    use zune_core::options::DecoderOptions;
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::Luma)
        .set_max_width(1 << 16)
        .set_max_height(1 << 16);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder
        .decode_headers()
        .map_err(|e| IoError::Jpeg(format!("{e:?}")))?;
    let info = decoder.info().ok_or(IoError::BadHeader)?;
    let (width, height) = (usize::from(info.width), usize::from(info.height));
    let n = size(width, height)?;
    let pixels = decoder
        .decode()
        .map_err(|e| IoError::Jpeg(format!("{e:?}")))?;
    if pixels.len() != n {
        return Err(IoError::Jpeg(format!(
            "{} samples decoded for {width} × {height}",
            pixels.len()
        )));
    }
    Ok(GrayImage {
        pixels,
        width,
        height,
    })
}

/// Whether `bytes` start like a JPEG file (SOI marker then another marker).
fn is_jpeg(bytes: &[u8]) -> bool {
    bytes.len() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF
}

/// Bit depth of a PNG's IHDR chunk (byte 24), `None` for a file too short to hold it.
fn png_bit_depth(bytes: &[u8]) -> Option<u8> {
    bytes.get(24).copied()
}

/// Decodes a PGM, PNG or JPEG from bytes, recognised by their magic bytes.
///
/// # Errors
/// [`IoError`].
pub fn decode_image(bytes: &[u8]) -> Result<GrayImage, IoError> {
    if bytes.starts_with(b"\x89PNG") {
        decode_png(bytes)
    } else if is_jpeg(bytes) {
        decode_jpeg(bytes)
    } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        decode_pgm(bytes)
    } else {
        Err(IoError::BadHeader)
    }
}

/// Reads a PGM, PNG or JPEG file (by its magic bytes).
///
/// # Errors
/// [`IoError`].
pub fn read_image(path: &Path) -> Result<GrayImage, IoError> {
    decode_image(&std::fs::read(path)?)
}

/// Reads an 8-bit PNG, JPEG or PGM file as [`read_image`] does, but refuses a 16-bit PNG
/// ([`IoError::SixteenBit`]) instead of converting it.
///
/// # Errors
/// [`IoError`].
pub fn read_image_8bit(path: &Path) -> Result<GrayImage, IoError> {
    let bytes = std::fs::read(path)?;
    if bytes.starts_with(b"\x89PNG") && png_bit_depth(&bytes) == Some(16) {
        return Err(IoError::SixteenBit);
    }
    decode_image(&bytes)
}

/// Writes a PGM (extension `.pgm`) or PNG (anything else) file.
///
/// # Errors
/// [`IoError`].
pub fn write_image(path: &Path, image: &ImageView<'_, u8>) -> Result<(), IoError> {
    let bytes = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pgm"))
    {
        encode_pgm(image)
    } else {
        encode_png(image)?
    };
    std::fs::File::create(path)?.write_all(&bytes)?;
    Ok(())
}
