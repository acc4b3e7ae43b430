//! Integer-only policy (filled by the firmware issue).
