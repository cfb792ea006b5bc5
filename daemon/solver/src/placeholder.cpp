// Placeholder until the solver lands; remove it then.
