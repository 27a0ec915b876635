"""fabgen."""
