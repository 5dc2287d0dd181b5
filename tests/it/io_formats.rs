//! Integration tests: io_formats.
