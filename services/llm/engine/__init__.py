"""The LLM server's domain core: weights, batched sampling, embeddings. No HTTP imports."""
