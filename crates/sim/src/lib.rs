//! The capture simulator (stub; being written).
