//! PGM and PNG round trips, JPEG against OpenCV's decoder, and malformed files (std
//! feature).
#![cfg(feature = "std")]

use relais_features::io::{
    decode_image, decode_jpeg, decode_pgm, decode_png, encode_pgm, encode_png, read_image,
    read_image_8bit, IoError,
};
use relais_features::ImageView;
use relais_test_support::texture;

#[test]
fn pgm_and_png_round_trip() {
    let (w, h) = (37, 23);
    let pixels = texture(w, h, 2);
    let view = ImageView::new(&pixels, w, h, w).unwrap();
    let pgm = decode_pgm(&encode_pgm(&view)).unwrap();
    assert_eq!((pgm.width, pgm.height), (w, h));
    assert_eq!(pgm.pixels, pixels);
    let png = decode_png(&encode_png(&view).unwrap()).unwrap();
    assert_eq!(png.pixels, pixels);
}

#[test]
fn ascii_pgm_with_comments_and_maxval() {
    let text = b"P2\n# a comment\n3 2\n# another\n15\n0 15 7\n1 2 3\n";
    let img = decode_pgm(text).unwrap();
    assert_eq!((img.width, img.height), (3, 2));
    assert_eq!(img.pixels, vec![0, 255, 119, 17, 34, 51]);
}

#[test]
fn malformed_files_are_errors() {
    assert!(matches!(
        decode_pgm(b"P6\n1 1\n255\n\0"),
        Err(IoError::BadHeader)
    ));
    assert!(matches!(
        decode_pgm(b"P5\n4 4\n255\n\0\0"),
        Err(IoError::Truncated)
    ));
    assert!(matches!(
        decode_pgm(b"P5\n0 4\n255\n"),
        Err(IoError::BadSize)
    ));
    assert!(matches!(
        decode_pgm(b"P5\n99999 99999\n255\n"),
        Err(IoError::BadSize)
    ));
    assert!(matches!(
        decode_pgm(b"P5\n1 1\n65535\n\0\0"),
        Err(IoError::Unsupported)
    ));
    assert!(matches!(
        decode_png(b"\x89PNG\r\n\x1a\nnot really"),
        Err(IoError::Png(_))
    ));
}

fn jpeg_fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/features/jpeg")
        .join(name)
}

#[test]
fn jpeg_luma_matches_libjpeg_within_two_grey_levels() {
    // OpenCV's libjpeg and zune-jpeg use different IDCTs and colour conversions: the
    // decoded luma agrees to a couple of grey levels, and on average to a fraction of one.
    for name in ["grey", "colour", "progressive"] {
        let ours = read_image(&jpeg_fixture(&format!("{name}.jpg"))).unwrap();
        let theirs = read_image(&jpeg_fixture(&format!("{name}.pgm"))).unwrap();
        assert_eq!((ours.width, ours.height), (61, 43), "{name}");
        assert_eq!((theirs.width, theirs.height), (61, 43), "{name}");
        let diffs: Vec<i32> = ours
            .pixels
            .iter()
            .zip(&theirs.pixels)
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .collect();
        let max = diffs.iter().copied().max().unwrap();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        assert!(max <= 2 && mean < 0.5, "{name}: max {max}, mean {mean}");
    }
}

#[test]
fn sixteen_bit_png_is_refused_by_the_8_bit_reader_only() {
    let path = jpeg_fixture("sixteen.png");
    assert!(matches!(read_image_8bit(&path), Err(IoError::SixteenBit)));
    let converted = read_image(&path).unwrap();
    assert_eq!((converted.width, converted.height), (61, 43));
    // The 8-bit reader takes 8-bit files of every kind.
    assert!(read_image_8bit(&jpeg_fixture("grey.jpg")).is_ok());
    assert!(read_image_8bit(&jpeg_fixture("grey.pgm")).is_ok());
}

#[test]
fn truncated_or_foreign_bytes_are_errors_not_panics() {
    let jpeg = std::fs::read(jpeg_fixture("colour.jpg")).unwrap();
    for cut in [3, 20, 200, jpeg.len() / 2, jpeg.len() - 2] {
        // A cut stream may decode with grey blocks or fail; it never panics.
        let _ = decode_jpeg(&jpeg[..cut]);
    }
    assert!(decode_jpeg(b"\xFF\xD8\xFF").is_err());
    assert!(matches!(
        decode_image(b"GIF89a...."),
        Err(IoError::BadHeader)
    ));
    assert!(matches!(decode_image(b""), Err(IoError::BadHeader)));
}
