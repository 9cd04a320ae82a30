"""The expert: frequency-domain ILC across trials (paper eqs. 1-5), its convergence
certificate, the action node, and the builder of the expert dataset (whose format is the
expert_dataset package's)."""
