//! Procedural macros of flatcrypt: `flat_system!` (see `docs/flat-systems.md`).
