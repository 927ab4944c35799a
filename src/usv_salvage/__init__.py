"""usv-salvage."""
