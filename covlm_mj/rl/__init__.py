"""Learning: the features extractor, ConsistencyPPO with its meta-action buffer, the consistency loss."""
