//! Small shared helpers: file reading with typed errors, hashing of inputs.
