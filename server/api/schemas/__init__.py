"""Request and response models, one module per use."""
