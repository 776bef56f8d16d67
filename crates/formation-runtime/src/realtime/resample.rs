//! Resampling (filled below).
