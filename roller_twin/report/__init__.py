"""Run reports: estimates against the simulator's truth (metrics tables) and plots along the bed."""
