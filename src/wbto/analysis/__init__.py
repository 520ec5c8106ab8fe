"""Analysis of saved results: data loading and plotting helpers (read saved data only)."""
