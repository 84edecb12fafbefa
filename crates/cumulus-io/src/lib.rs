//! What the Cumulus front ends (the command line and the viewer) read and write, in one place:
//! [`files`] (atomic writers of PNG, EXR, scene and data files, checks of output paths before any
//! work) and [`lut_cache`] (where particle LUTs are cached, from the environment). The renderer
//! library itself touches no files but the LUT cache it is given, and reads no environment.

pub mod files;
pub mod lut_cache;
