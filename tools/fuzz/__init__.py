"""Hostile-input campaign: crafted and mutated files through the command line (make fuzz)."""
