"""The ground floor's general helpers, used by every stage above: the atomic writer of every file
ftcgen writes (``writer``), where the package's resources are (``resources``), the strict compiler
flags the tests and the bench hold the C to (``cflags``). They import nothing of ftcgen but its errors."""
