"""Learned feedforward: the students (``students``: TAIL-ILC and its linear-latent variant,
LTI-ILC, basis_ff, NN-ILC, the planar nets and the neural field), a trained model
(``models``), ``train`` (``training``), the feedforward server (``serving``) and its
command-line clients (``clients``), each subpackage importing only those before it."""
