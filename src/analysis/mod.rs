//! Structure measures (DESIGN §5).
