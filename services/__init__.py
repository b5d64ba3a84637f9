"""One folder per platform service; each imports `shared`, never another service."""
