from insertkit.errors import ConfigError, DataError, InsertkitError, ModelError, SafetyFault


def test_hierarchy_and_reason():
    for cls in (ConfigError, DataError, ModelError):
        assert issubclass(cls, InsertkitError) and issubclass(cls, ValueError)
    f = SafetyFault("force_limit", "|F| = 31 N")
    assert f.reason == "force_limit" and "31 N" in str(f) and isinstance(f, InsertkitError)
