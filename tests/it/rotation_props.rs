//! Integration tests: rotation_props.
