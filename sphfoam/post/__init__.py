"""Post-processing helpers for the validation studies (peaks, false zeros, snapshots)."""
