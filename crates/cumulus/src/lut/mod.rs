//! The reference particle's precomputed lighting (Yusov 2014, "Pre-computed lighting"): the
//! optical-depth LUT of the noisy particle and the single- and multiple-scattering LUTs of the
//! homogeneous sphere, computed by compute passes.

pub mod optical_depth;
pub mod scattering;
pub mod cache;
