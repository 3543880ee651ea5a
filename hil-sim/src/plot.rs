//! Plots of trajectories and fields (not written yet).
