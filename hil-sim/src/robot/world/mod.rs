//! The robot in a scene: pose, locomotion and the objects it acts on (not written yet).
