//! Pure survey processing: plan, segmentation, positions, levelling, gridding, targets.
