//! What the Cumulus front ends (the command line, the viewer and the Bevy plugin) read and write,
//! in one place: [`files`] (atomic writers of PNG, EXR, scene and data files, checks of output
//! paths before any work), [`lut_cache`] (where particle LUTs are cached, from the environment)
//! and [`lut_builds`] (particle LUTs built on a worker thread, off the frame loop). The renderer
//! library itself touches no files but the LUT cache it is given, and reads no environment.

pub mod files;
pub mod lut_builds;
pub mod lut_cache;
