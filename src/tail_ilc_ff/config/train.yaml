# Defaults of `ros2 run tail_ilc_ff train` (each can be overridden on the command line).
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
nn_hidden: [6, 6, 6]
nn_epochs: 60
nn_batch: 16384
ridge_alphas: [1.0e-6, 1.0e-4, 1.0e-2, 1.0]
validation_fraction: 0.1          # of the training trajectories, held out for the curves
eval_trajectories: 10             # e_train, e_test, peak tracking: averaged over this many
seed: 0
