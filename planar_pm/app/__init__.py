"""The paper's reproduction app: presets and metrics, run configuration, command line."""
