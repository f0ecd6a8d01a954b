//! Files around the container (stub; being written).
