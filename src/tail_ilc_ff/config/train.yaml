# Settings of `ros2 run tail_ilc_ff train` (each can be overridden on the command line);
# the one place their values live.
# Table I of the paper: TAIL-ILC n_l -> 3 x 800 -> n_l, NN-ILC 4 -> 3 x 6 -> 1, Adam,
# lr 1e-3, 5000 epochs, minibatch 128. NN-ILC trains on every sample of every training
# trajectory (618 x 20833 = 12.9 million samples): minibatches of 128 would make an epoch
# 100 000 steps, so it uses minibatches of 16384 and 60 epochs (about the same number of
# gradient steps as TAIL-ILC's 5000 epochs x 5 minibatches, on 128x as many samples).
reconstruction_tolerance: 0.002   # n_l: smallest with mean ||f - T_D T_E f|| <= this x mean ||f||
n_l: 0                            # fixed latent size for both bases; 0 = choose from the tolerance
max_n_l: 618
tail_hidden: [800, 800, 800]
tail_epochs: 5000
tail_batch: 128
learning_rate: 0.001
nn_hidden: [6, 6, 6]              # nn_ilc
nn_epochs: 60
nn_batch: 16384
ridge_alphas: [1.0e-6, 1.0e-4, 1.0e-2, 1.0]   # tail_ilc_lin: chosen on held-out trajectories
lti_taps: 4096                    # lti_ilc: impulse response kept for lags |m| <= this [samples]
lti_ridge: 1.0e-9                 # lti_ilc: ridge, relative to the largest bin power
basis_pitch_range_m: [0.004, 0.2] # basis_ff: candidate pitches of the position dependence [m]
basis_max_harmonic: 5             # basis_ff: wavevectors max(|n_x|, |n_y|) <= this tried on held-out data
basis_candidates: 2               # basis_ff: periodogram peaks per direction tried on held-out data
basis_min_gain: 0.0005            # basis_ff: keep the fewest wavevectors within this share of the best held-out error
planar_hidden: [32, 32, 32]       # nn_planar: hidden layers
planar_stride: 4                  # nn_planar: every n-th sample of every task is a training sample
planar_epochs: 20
planar_batch: 4096
seq_channels: 16                  # seq_ilc: channels of the temporal convolutional network
seq_kernel: 5                     # seq_ilc: kernel of its dilated convolutions (dilations 1, 2, 4, ...)
seq_levels: 6                     # seq_ilc: residual blocks
seq_decimation: 4                 # seq_ilc: it runs at decimation x Ts (f is band-limited by Q)
seq_window: 1024                  # seq_ilc: training windows [decimated samples]
seq_epochs: 20
seq_batch: 16
novelty_margin: 1.25              # novelty 1 = this x the training class's top speed per direction, largest size
novelty_place_margin: 0.25        # novelty 1 = this share of the training positions' box beyond it
validation_fraction: 0.1          # of the training tasks, held out: every choice (the default policy too) is made on them
eval_trajectories: 10             # e_train, e_test, peak tracking: averaged over this many
tracking_seed: 0                  # which trajectories the metrics draw (seed + 1..4 per metric)
seed: 0                           # split, net initialization, minibatches
