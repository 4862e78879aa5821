"""The critical-object chain-of-thought VLM step: panorama, three-turn dialogue, backends, plan parser."""
