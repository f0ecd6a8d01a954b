//! The `.sslf` container (stub; being written).
