//! Scene files: which models a demonstration needs (not written yet).
