"""Study files (TOML) shipped with mm_fac: planners x contact models x arms on seeded pairs."""
