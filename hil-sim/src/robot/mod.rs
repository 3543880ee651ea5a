//! The bistable kirigami robot: unit energy and magnetics, body, locomotion.
