//! Cross-crate tests of feedtwin; the tests live in tests/.
