// Placeholder so the library has a source until the drivers land; remove it then.
