//! Import tests, in one test binary to keep linking cheap.

mod assets;
mod common;
mod errors;
mod gltf;
mod hostile;
mod obj;
