import pytest

from ssffao.settings import Settings


def test_defaults_are_the_papers_but_for_the_bins():
    s = Settings()
    assert s.directions == 16 and s.orientations == 8 and s.views == 1
    # the paper's B0 = 10 and levels at the sector's width, halved and narrowed
    # (docs/benchmarks.md, "The defaults of 2026-12-25")
    assert (s.b0, s.far_spacing) == (5, 0.8)
    assert s.falloff == "rational" and s.radius is None  # automatic, per G-buffer
    assert Settings(radius=2.0).falloff_fn.name == "rational"
    with pytest.raises(ValueError, match="radius is None"):
        s.falloff_fn


@pytest.mark.parametrize("kwargs, match", [
    (dict(directions=15), "even"),
    (dict(directions=2), "directions must be between"),
    (dict(directions=2.5), "integer"),
    (dict(b0=0), "b0"),
    (dict(views=3), "views"),
    (dict(view_tilt_deg=0), "view_tilt_deg"),
    (dict(view_tilt_deg=75), "view_tilt_deg"),
    (dict(near_radius=-1), "near_radius"),
    (dict(near_step=0), "near_step"),
    (dict(radius=0), "radius"),
    (dict(radius=float("nan")), "radius"),
    (dict(falloff="nope"), "unknown falloff"),
    (dict(lod="yes"), "lod"),
    (dict(guard=(1,)), "guard"),
    (dict(guard=(1, -1)), "guard gy"),
    (dict(quadrature=0), "quadrature"),
    (dict(falloff_distance="mid"), "falloff_distance"),
    (dict(far_spacing=0), "far_spacing"),
    (dict(sector_scale=-1), "sector_scale"),
])
def test_impossible_settings_are_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        Settings(**kwargs)


def test_replace_validates_and_digest_changes():
    s = Settings()
    assert s.replace(directions=32).directions == 32
    with pytest.raises(ValueError):
        s.replace(directions=7)
    assert s.digest() != s.replace(radius=2.0).digest()
    assert s.digest() == Settings().digest()


def test_a_falloff_object_carries_its_radius_into_digest_and_replace():
    """A ``Falloff`` object's radius is the settings' radius: two radii give two digests
    (a resumed bake must not keep the other radius's output), ``replace(radius=)``
    rebuilds it, and it hashes like the same falloff given by name."""
    from ssffao.falloff import Falloff
    a = Settings(falloff=Falloff("rational", 5.0))
    b = Settings(falloff=Falloff("rational", 0.2))
    assert (a.radius, b.radius) == (5.0, 0.2)
    assert a.digest() != b.digest()
    c = a.replace(radius=2.0)
    assert c.falloff_fn.radius == 2.0
    assert c.digest() == Settings(falloff="rational", radius=2.0).digest()
    user = Settings(falloff=Falloff.from_function(lambda d: 1.0 / (1.0 + d * d), 1.0))
    assert user.replace(radius=3.0).falloff_fn.radius == 3.0
    assert user.digest() != user.replace(radius=3.0).digest()


def test_a_user_falloff_is_keyed_by_its_table_everywhere_and_stably():
    """The settings digest, the reference cache's key and the bake's resume key all take
    a user falloff's table hash from ``Falloff.table_digest``; its values are pinned, so a
    bake resumed by a later version keeps its outputs (the three keys were once computed
    three ways). Another function gives another key in each."""
    from ssffao import evaluation
    from ssffao.bake import methods
    from ssffao.falloff import Falloff
    f = Falloff.from_function(lambda d: 1 / (1 + d * d), 2.0, name="mine")
    # every field is in the digest: the one pinned is that of the settings of 2026-12-15
    # (sector_scale 0.25 was the default then), so a change of a default does not move it
    s = Settings(falloff=f, radius=2.0, sector_scale=0.25, b0=10, far_spacing=1.0)
    assert f.table_digest() == "05de758cb48fecc86069ba6b5f5d6e802dd22275"
    assert s.digest() == "7330b1eda0703216"
    assert Settings(falloff=f, radius=2.0).digest() != s.digest()
    assert evaluation._falloff_key(f) == "mine-2-05de758c"
    assert methods._falloff_key(s)["table"] == f.table_digest()
    g = Falloff.from_function(lambda d: 1 / (1 + d), 2.0, name="mine")
    t = Settings(falloff=g, radius=2.0)
    assert g.table_digest() != f.table_digest() and t.digest() != s.digest()
    assert evaluation._falloff_key(g) != evaluation._falloff_key(f)
    assert methods._falloff_key(t) != methods._falloff_key(s)
    assert Falloff("rational", 2.0).table_digest() == Falloff("linear", 1.0).table_digest()
