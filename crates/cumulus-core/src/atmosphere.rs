//! CPU twin of the atmosphere model (filled in alongside the WGSL passes).
