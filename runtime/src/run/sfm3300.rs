//! SFM3300 (in progress).
