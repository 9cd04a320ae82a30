"""Learned feedforward: TAIL-ILC (DPCA encoder, MLP in latent space, DPCA decoder), its
linear-latent variant, NN-ILC and mass feedforward; training, model files, serving."""
