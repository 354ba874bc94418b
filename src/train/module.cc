// Placeholder translation unit; the module's sources live beside it.
