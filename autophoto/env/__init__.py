"""The photographer's environment: view banks and thresholds, the paper's reward."""
