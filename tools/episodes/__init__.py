"""Episodes: the file format, apartment and dataset episodes, the seen/unseen benchmark set."""
