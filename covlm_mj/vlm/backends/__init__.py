"""VLM backends behind one batched interface: `seg`, `oracle`, `hf`, `openai`."""
