//! The server (filled by the server issue).
