//! The real-time coordinator (filled below).
