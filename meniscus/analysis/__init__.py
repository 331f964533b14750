"""Looking at runs: pictures and measurements made from an output folder."""
