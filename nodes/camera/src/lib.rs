//! placeholder
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("intrinsics: {0}")]
    Intrinsics(String),
    #[error("pose: {0}")]
    Pose(String),
}
