//! PGM and PNG round trips and malformed files (std feature).
#![cfg(feature = "std")]

use relais_features::io::{decode_pgm, decode_png, encode_pgm, encode_png, IoError};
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
