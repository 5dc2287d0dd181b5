//! Point-cloud file formats.
