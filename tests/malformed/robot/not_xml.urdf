this is { not xml
