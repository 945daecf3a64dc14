"""compare_torch.py rows for the text branch (bench_text): mssplace's TF-IDF + exact PCA
against scikit-learn's TfidfVectorizer() + PCA(n_components=128, svd_solver="full").

Same work on both sides: fit the vectorizer and the PCA on 20,000 synthetic descriptions
of 50..70 words (the generator below is bench_text.cpp's, line for line: splitmix64,
a 1,000-word vocabulary, triangular word choice, commas, capitalised first word), then
transform the same descriptions again from raw text. sklearn's PCA needs the dense
[20000, V] matrix (it rejects sparse input); mssplace never densifies it.
"""
_MASK = (1 << 64) - 1


def _corpus(n):
    syl = ["ka", "lo", "mi", "ne", "ru", "sa", "to", "vi", "ze", "po", "qu", "de", "fa", "gi", "hu", "ja"]
    vocab = 1000
    words = [syl[i % 16] + syl[(i // 16) % 16] + syl[(i // 256) % 16] for i in range(vocab)]
    state = [2024]

    def splitmix():
        state[0] = (state[0] + 0x9E3779B97F4A7C15) & _MASK
        z = state[0]
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
        return z ^ (z >> 31)

    docs = []
    for _ in range(n):
        length = 50 + splitmix() % 21
        parts = []
        for j in range(length):
            a, b = splitmix() % vocab, splitmix() % vocab
            w = words[min(a, b)]
            if j == 0:
                w = w[0].upper() + w[1:]
            if splitmix() % 8 == 0:
                w += ","
            parts.append(w + (" " if j + 1 < length else "."))
        docs.append("".join(parts))
    return docs


def _fit_transform(n, k):
    from sklearn.decomposition import PCA
    from sklearn.feature_extraction.text import TfidfVectorizer
    docs = _corpus(n)

    def step():
        vec = TfidfVectorizer()
        x = vec.fit_transform(docs)
        pca = PCA(n_components=k, svd_solver="full").fit(x.toarray())
        pca.transform(vec.transform(docs).toarray())
    return step


def _tfidf_only(n):
    from sklearn.feature_extraction.text import TfidfVectorizer
    docs = _corpus(n)
    return lambda: TfidfVectorizer().fit_transform(docs)


def rows(threads):
    return [
        {"name": "text tfidf+pca fit+transform 20000", "bench": "bench_text",
         "filter": "^BM_TextTfidfPcaFitTransform/20000/real_time$", "torch": _fit_transform(20000, 128)},
        {"name": "text tfidf fit_transform 20000", "bench": "bench_text",
         "filter": "^BM_TextTfidfFitTransform/20000/real_time$", "torch": _tfidf_only(20000)},
    ]
