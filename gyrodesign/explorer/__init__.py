"""The interactive design explorer (``gyrodesign explore``): a Bokeh page on localhost where
the gyroscope's design is moved and the modes watched; ``state`` computes what it shows
without a browser, ``page`` binds it to widgets and figures, ``server`` serves it."""
