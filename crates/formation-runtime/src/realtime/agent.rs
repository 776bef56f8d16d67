//! The real-time agent (`formation launch --clock realtime`): not built yet; see issue 13.
