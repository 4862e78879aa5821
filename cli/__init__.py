"""The `covlm` command line (installed as covlm_mj.cli): it parses arguments and calls the library."""
