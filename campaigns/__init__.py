"""The campaign specs (TOML), shipped inside the package `tracked_fmus` as `tracked_fmus.campaigns`."""
