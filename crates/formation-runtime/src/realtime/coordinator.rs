//! The real-time coordinator (`formation launch --clock realtime`): not built yet; see issue 13.
