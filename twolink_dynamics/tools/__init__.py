"""Command-line tools of the package (the main job, bag tools, plots)."""
