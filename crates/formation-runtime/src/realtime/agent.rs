//! The real-time agent (filled below).
