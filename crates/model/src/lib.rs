//! The scene surface light field model (stub; being written).
