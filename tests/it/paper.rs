//! Integration tests: paper.
