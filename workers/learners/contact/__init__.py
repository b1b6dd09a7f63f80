"""Contact-location learning (ch. 4): where to push an unseen object so that it travels straight or turns.

Pure modules: `scores` (push-stability, eq. 14, and the rotate score), `features` (the 96-d local and global
shape histograms of a contact), `model` (the exponentiated chi-squared kernel SVR and its model file), `dataset`
(training examples from recorded pushes), `learner` (training, and scoring an outline), `validation` (the
leave-one-object-out validation of ch. 4.3: Table 8, Figures 36, 37, 41). `worker` is the bus adapter
(``learn/contact/score``).
"""
