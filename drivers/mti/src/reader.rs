//! An [`embedded_io::Read`] adapter: bytes from any no_std byte stream (a UART driver, a
//! DMA ring) into the frame decoder.

use crate::frame::{Decoder, DecoderStats, Frame};

/// Reads chunks from `R` and hands out the frames they complete.
///
/// ```
/// use relais_mti::FrameReader;
/// let bytes: &[u8] = &[0x00, 0xFA, 0xFF, 0x31, 0x00, 0xD0, 0xFA, 0xFF, 0x11, 0x00, 0xF0];
/// let mut reader = FrameReader::new(bytes);
/// let mut mids = Vec::new();
/// while reader.poll(|f| mids.push(f.mid))? > 0 {}
/// assert_eq!(mids, [0x31, 0x11]);
/// # Ok::<(), core::convert::Infallible>(())
/// ```
#[derive(Debug)]
pub struct FrameReader<R> {
    reader: R,
    decoder: Decoder,
    chunk: [u8; 64],
}

impl<R: embedded_io::Read> FrameReader<R> {
    /// A reader over `reader` with the default decoder.
    pub fn new(reader: R) -> Self {
        Self::with_decoder(reader, Decoder::new())
    }

    /// A reader with a configured decoder (e.g. a smaller maximum payload).
    pub fn with_decoder(reader: R, decoder: Decoder) -> Self {
        FrameReader {
            reader,
            decoder,
            chunk: [0; 64],
        }
    }

    /// Reads once (up to 64 bytes) and calls `on_frame` for every frame completed; returns
    /// the bytes read, 0 at the end of the stream (after flushing the decoder).
    ///
    /// # Errors
    /// The reader's error.
    pub fn poll(&mut self, mut on_frame: impl FnMut(Frame<'_>)) -> Result<usize, R::Error> {
        let n = self.reader.read(&mut self.chunk)?;
        if n == 0 {
            self.decoder.finish(&mut on_frame);
        } else {
            self.decoder.feed(&self.chunk[..n], &mut on_frame);
        }
        Ok(n)
    }

    /// The line fell quiet (the reader timed out or has nothing for now): see
    /// [`Decoder::idle`].
    pub fn idle(&mut self, on_frame: impl FnMut(Frame<'_>)) {
        self.decoder.idle(on_frame);
    }

    /// The decoder's counters.
    pub fn stats(&self) -> &DecoderStats {
        self.decoder.stats()
    }

    /// The underlying reader back.
    pub fn into_inner(self) -> R {
        self.reader
    }
}
