"""MuJoCo simulation of a hand and an object: model, drives, runs, hold tests (imports the core only)."""
