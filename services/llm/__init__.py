"""The embedded OpenAI-compatible LLM server (SmolLM2-135M-Instruct, all-MiniLM-L6-v2)."""
