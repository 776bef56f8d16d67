//! Resampling real-time records onto the output grid: not built yet; see issue 13.
