//! The structure-of-arrays point store.
