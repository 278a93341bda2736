"""Analysis of trials: phases, the paper's labels, features, classifiers, model files, experiment."""
