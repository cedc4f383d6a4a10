//! Files are safe: atomic writes, outputs never replace inputs, recordings never truncated.
