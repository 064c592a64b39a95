//! Import tests, in one test binary to keep linking cheap.

mod assets;
mod common;
mod errors;
mod far;
mod gltf;
mod hostile;
mod obj;
