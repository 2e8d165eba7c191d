"""Training: score a trainee's cuts against a reference, records of each session, exercises and class
summaries. It uses the pruning engine (model, pruning) and adds the file I/O and plots the engine leaves out."""
