"""The expert: frequency-domain ILC across trials (paper eqs. 1-5), its convergence
certificate, the action node, and the expert dataset of the trajectory class."""
