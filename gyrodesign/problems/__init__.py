"""Problem files (``problems/*.toml``): the application storey's readers of the optimal-control,
synthesis and calibration problems, each building its problem with the library's own types."""
