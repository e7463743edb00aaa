"""Theory against simulation: contact-stability episodes in batches, empirical stability maps
compared with the LTI analysis, and fault scenarios."""
